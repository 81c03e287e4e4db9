"""``hfa-gcs mode NAME``: change the flight mode with MAV_CMD_DO_SET_MODE.

ArduPlane numbering (MANUAL 0, AUTOTUNE 8, GUIDED 15, ...): p1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
p2 = the mode number, as MAVProxy's ``mode`` and QGC send for ArduPilot. The ack is checked, then
the next heartbeats are watched for the new ``custom_mode`` (reported, not required: a vehicle may
leave a mode at once, e.g. AUTOTUNE when a short learning run ends).
"""

from __future__ import annotations

import sys

from gcs_tools import acks, cli
from gcs_tools.protocol import ARDUPLANE_MODES, mavlink, mode_name

PROG = "hfa-gcs mode"
CONFIRM_S = 2.5


def parse_mode(text: str) -> tuple[str, int]:
    """(NAME, ArduPlane number) for a case-insensitive mode name; ValueError otherwise."""
    name = text.strip().upper()
    if name not in ARDUPLANE_MODES:
        raise ValueError(f"unknown mode {text!r}; ArduPlane modes: "
                         + ", ".join(sorted(ARDUPLANE_MODES, key=ARDUPLANE_MODES.get)))
    return name, ARDUPLANE_MODES[name]


def set_mode_params(number: int) -> tuple[float, ...]:
    return (float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(number))


def format_result(name: str, number: int, ack: acks.AckResult, confirmed: str | None) -> str:
    """``mode GUIDED (15): ACCEPTED; heartbeat shows GUIDED``."""
    line = f"mode {name} ({number}): {ack.describe()}"
    if ack.accepted:
        line += f"; heartbeat shows {confirmed}" if confirmed else "; no heartbeat seen since"
    return line


def build_parser():
    p = cli.parser(PROG, __doc__.splitlines()[0])
    p.add_argument("name", help="mode name, e.g. MANUAL, GUIDED, AUTOTUNE")
    p.add_argument("--ack-timeout", type=cli.positive_float, default=cli.DEFAULT_ACK_TIMEOUT_S,
                   metavar="S", help="seconds to wait for the COMMAND_ACK")
    cli.add_link_arguments(p)
    return p


def _confirm(link, number: int) -> str | None:
    """The mode of the first heartbeat showing ``number``, else of the last one, within 2.5 s."""
    t0 = link.clock()
    last = None
    while link.clock() - t0 < CONFIRM_S:
        msg = link.recv(CONFIRM_S - (link.clock() - t0))
        if msg is not None and msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == \
                link.target_component:
            last = mode_name(msg.autopilot, msg.custom_mode)
            if msg.custom_mode == number:
                return last
    return last


def main(argv: list[str] | None = None, connect=None) -> int:
    try:
        args = cli.parse(build_parser(), argv)
        name, number = parse_mode(args.name)
    except (cli.UsageError, ValueError) as exc:
        return cli.usage_error(PROG, exc)

    def body(link) -> int:
        ack = acks.run_command(link, mavlink.MAV_CMD_DO_SET_MODE, set_mode_params(number),
                               args.ack_timeout)
        if not ack.accepted:
            return cli.fail(PROG, format_result(name, number, ack, None))
        print(format_result(name, number, ack, _confirm(link, number)))
        return cli.EXIT_OK

    return cli.with_link(PROG, args, body, connect)


if __name__ == "__main__":
    sys.exit(main())
