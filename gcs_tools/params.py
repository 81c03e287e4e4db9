"""``hfa-gcs params list | get NAME | set NAME VALUE``: the MAVLink parameter protocol.

``list`` sends PARAM_REQUEST_LIST, collects PARAM_VALUE by index and asks again (by index) for
the ones lost; ``get`` sends PARAM_REQUEST_READ by name; ``set`` sends PARAM_SET and reports the
value the vehicle echoes. A vehicle echoes the unchanged value when it refuses a set, so a set
whose echo differs from the request (at float32 precision) exits 1 with the reason if the
vehicle gave one. Integer parameters are C-cast for ArduPilot, bytewise for other autopilots.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

from gcs_tools import acks, cli
from gcs_tools.protocol import (
    c_cast_encoding,
    decode_param,
    encode_param,
    float32,
    is_integer_type,
    mavlink,
    text_of,
)

PROG = "hfa-gcs params"
PARAM_ID_MAX_CHARS = 16
RESEND_PERIOD_S = 0.5
LIST_IDLE_S = 1.0  # after this long without a new PARAM_VALUE, ask for the missing ones


@dataclass(frozen=True)
class Param:
    name: str
    value: float | int
    type: int
    index: int
    count: int


def param_from_msg(msg, c_cast: bool) -> Param:
    return Param(text_of(msg.param_id), decode_param(msg.param_value, msg.param_type, c_cast),
                 msg.param_type, msg.param_index, msg.param_count)


def check_name(name: str) -> str:
    """A valid parameter name (1..16 printable ASCII characters), else ValueError."""
    if not 0 < len(name) <= PARAM_ID_MAX_CHARS or not name.isascii() or not name.isprintable():
        raise ValueError(f"parameter name {name!r} must be 1..{PARAM_ID_MAX_CHARS} "
                         "printable ASCII characters")
    return name


def parse_value(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"value {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"value {text!r} is not finite")
    return value


def format_value(value: float | int, param_type: int) -> str:
    """Integers as integers, floats with up to 7 significant digits (float32 precision)."""
    if is_integer_type(param_type):
        return str(int(value))
    return f"{value:.7g}"


def type_name(param_type: int) -> str:
    entry = mavlink.enums["MAV_PARAM_TYPE"].get(param_type)
    return entry.name.removeprefix("MAV_PARAM_TYPE_") if entry else f"TYPE_{param_type}"


def format_param(p: Param) -> str:
    return f"{p.name:<16s} {format_value(p.value, p.type):>14s}  {type_name(p.type)}"


def format_table(params: list[Param]) -> list[str]:
    """One line per parameter in index order."""
    return [format_param(p) for p in sorted(params, key=lambda p: (p.index, p.name))]


def echo_matches(requested: float, echoed: float | int, param_type: int) -> bool:
    """Did the vehicle apply ``requested``? (INT types compare rounded, REAL32 as float32.)"""
    if is_integer_type(param_type):
        return int(round(requested)) == int(echoed)
    return float32(requested) == float32(float(echoed))


# --- protocol loops --------------------------------------------------------------------------
def _name_bytes(name: str) -> bytes:
    return name.encode("ascii")


def read_params(link, names: tuple[str, ...] | list[str], timeout_s: float = 3.0,
                on_message=None) -> dict[str, Param]:
    """PARAM_REQUEST_READ each name (resent every 0.5 s) until all answered or timeout."""
    c_cast = c_cast_encoding(link.autopilot)
    wanted = set(names)
    got: dict[str, Param] = {}
    t0 = link.clock()
    next_send = t0
    while wanted - got.keys() and link.clock() - t0 < timeout_s:
        if link.clock() >= next_send:
            for name in sorted(wanted - got.keys()):
                link.send(mavlink.MAVLink_param_request_read_message(
                    link.target_system, link.target_component, _name_bytes(name), -1))
            next_send = link.clock() + RESEND_PERIOD_S
        msg = link.recv(max(0.0, min(next_send, t0 + timeout_s) - link.clock()))
        if msg is None:
            continue
        if on_message is not None:
            on_message(msg)
        if msg.get_type() == "PARAM_VALUE":
            p = param_from_msg(msg, c_cast)
            if p.name in wanted:
                got[p.name] = p
    return got


def fetch_all(link, timeout_s: float = 20.0) -> tuple[list[Param], int | None]:
    """All parameters: (params, param_count announced or None if nothing arrived)."""
    c_cast = c_cast_encoding(link.autopilot)
    by_index: dict[int, Param] = {}
    count: int | None = None
    t0 = link.clock()
    link.send(mavlink.MAVLink_param_request_list_message(link.target_system,
                                                         link.target_component))
    last_new = link.clock()
    while link.clock() - t0 < timeout_s:
        if count is not None and len(by_index) >= count:
            break
        msg = link.recv(min(LIST_IDLE_S, t0 + timeout_s - link.clock()))
        if msg is not None and msg.get_type() == "PARAM_VALUE":
            p = param_from_msg(msg, c_cast)
            count = p.count
            if 0 <= p.index < p.count and p.index not in by_index:
                by_index[p.index] = p
                last_new = link.clock()
            continue
        if link.clock() - last_new >= LIST_IDLE_S:
            if count is None:
                link.send(mavlink.MAVLink_param_request_list_message(link.target_system,
                                                                     link.target_component))
            else:
                for i in sorted(set(range(count)) - by_index.keys())[:20]:
                    link.send(mavlink.MAVLink_param_request_read_message(
                        link.target_system, link.target_component, b"", i))
            last_new = link.clock()
    return list(by_index.values()), count


@dataclass(frozen=True)
class SetResult:
    name: str
    requested: float
    echoed: Param | None
    reason: str = ""

    @property
    def applied(self) -> bool:
        return self.echoed is not None and echo_matches(self.requested, self.echoed.value,
                                                        self.echoed.type)


def format_set(r: SetResult) -> str:
    if r.echoed is None:
        return f"{r.name}: no PARAM_VALUE echo (unknown parameter or no answer)" + (
            f": {r.reason}" if r.reason else "")
    shown = format_value(r.echoed.value, r.echoed.type)
    if r.applied:
        return f"{r.name} = {shown} (echoed)"
    why = f": {r.reason}" if r.reason else ""
    return f"{r.name}: set to {r.requested:g} rejected, vehicle keeps {shown}{why}"


def set_param(link, name: str, value: float, timeout_s: float = 3.0) -> SetResult:
    """Read the type, PARAM_SET, wait for the echo (resent every 0.5 s)."""
    current = read_params(link, [name], timeout_s).get(name)
    if current is None:
        return SetResult(name, value, None)
    c_cast = c_cast_encoding(link.autopilot)
    wire = encode_param(value, current.type, c_cast)
    t0 = link.clock()
    next_send = t0
    reason = ""
    echoed: Param | None = None
    while link.clock() - t0 < timeout_s:
        if link.clock() >= next_send:
            link.send(mavlink.MAVLink_param_set_message(
                link.target_system, link.target_component, _name_bytes(name), wire,
                current.type))
            next_send = link.clock() + RESEND_PERIOD_S
        msg = link.recv(max(0.0, min(next_send, t0 + timeout_s) - link.clock()))
        if msg is None:
            continue
        reason = acks.refusal_reason(msg) or reason
        if msg.get_type() == "PARAM_VALUE" and text_of(msg.param_id) == name:
            echoed = param_from_msg(msg, c_cast)
            break
    if echoed is not None and not echo_matches(value, echoed.value, echoed.type) and not reason:
        reason = acks.wait_reason(link, "", None)  # the refusal's STATUSTEXT may trail
    return SetResult(name, value, echoed, reason)


# --- command line ------------------------------------------------------------------------------
def build_parser():
    p = cli.parser(PROG, __doc__.splitlines()[0])
    sub = p.add_subparsers(dest="action", required=True, metavar="list|get|set",
                           parser_class=cli.OneLineParser)
    for name, help_ in (("list", "all parameters"), ("get", "one parameter"),
                        ("set", "change one parameter")):
        s = sub.add_parser(name, help=help_)
        if name in ("get", "set"):
            s.add_argument("name", help="parameter name (<= 16 characters)")
        if name == "set":
            s.add_argument("value", help="new value")
        s.add_argument("--timeout", type=cli.positive_float, default=None, metavar="S",
                       help="seconds to wait for answers (default 3, list 20)")
        cli.add_link_arguments(s)
    return p


def main(argv: list[str] | None = None, connect=None) -> int:
    try:
        args = cli.parse(build_parser(), argv)
        if args.action in ("get", "set"):
            check_name(args.name)
        value = parse_value(args.value) if args.action == "set" else None
    except (cli.UsageError, ValueError) as exc:
        return cli.usage_error(PROG, exc)

    def body(link) -> int:
        if args.action == "list":
            params, count = fetch_all(link, args.timeout or 20.0)
            for line in format_table(params):
                print(line)
            if count is None:
                return cli.fail(PROG, "no PARAM_VALUE received")
            print(f"{len(params)} of {count} parameters")
            return cli.EXIT_OK if len(params) == count else cli.EXIT_FAILED
        if args.action == "get":
            p = read_params(link, [args.name], args.timeout or 3.0).get(args.name)
            if p is None:
                return cli.fail(PROG, f"{args.name}: no such parameter (no PARAM_VALUE)")
            print(format_param(p))
            return cli.EXIT_OK
        r = set_param(link, args.name, value, args.timeout or 3.0)
        if r.applied:
            print(format_set(r))
            return cli.EXIT_OK
        return cli.fail(PROG, format_set(r))

    return cli.with_link(PROG, args, body, connect)


if __name__ == "__main__":
    sys.exit(main())
