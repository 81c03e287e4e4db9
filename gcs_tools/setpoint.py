"""``hfa-gcs setpoint VALUE [--unit m/s|ft/s]``: command an airspeed with DO_CHANGE_SPEED.

Sends MAV_CMD_DO_CHANGE_SPEED with p1 = 0 (airspeed), p2 = the speed in m/s, p3 = -1 (throttle
unchanged), as MAVProxy's ``setspeed`` does, and prints the COMMAND_ACK. A refusal (DENIED,
FAILED, ...) exits 1 with the vehicle's reason; bad input exits 2 before anything is sent.
"""

from __future__ import annotations

import math
import sys

from gcs_tools import acks, cli
from gcs_tools.protocol import ft_s_from_m_s, m_s_from_ft_s, mavlink

PROG = "hfa-gcs setpoint"
UNITS = ("m/s", "ft/s")
THROTTLE_NO_CHANGE = -1.0


def parse_speed_m_s(text: str, unit: str = "m/s") -> float:
    """The airspeed in m/s from a command-line value; ValueError with a one-line reason.

    Rejects text that is not a number, NaN and infinities, and negative speeds (MAVLink's -1
    and -2 are "no change" and "cruise" codes, not speeds a user means to type here).
    """
    if unit not in UNITS:
        raise ValueError(f"unit must be one of {', '.join(UNITS)}, not {unit!r}")
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"speed {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"speed {text!r} is not finite")
    if value < 0:
        raise ValueError(f"speed {text} {unit} is negative")
    return m_s_from_ft_s(value) if unit == "ft/s" else value


def change_speed_params(speed_m_s: float) -> tuple[float, ...]:
    """DO_CHANGE_SPEED parameters: airspeed type, speed (m/s), throttle unchanged."""
    return (float(mavlink.SPEED_TYPE_AIRSPEED), speed_m_s, THROTTLE_NO_CHANGE)


def format_ack(speed_m_s: float, ack: acks.AckResult) -> str:
    """One line: ``airspeed setpoint 25.00 m/s (82.02 ft/s): ACCEPTED (12 ms)``."""
    head = f"airspeed setpoint {speed_m_s:.2f} m/s ({ft_s_from_m_s(speed_m_s):.2f} ft/s)"
    tail = f" ({1000 * ack.waited_s:.0f} ms)" if ack.result is not None else ""
    return f"{head}: {ack.describe()}{tail}"


def build_parser():
    p = cli.parser(PROG, __doc__.splitlines()[0])
    p.add_argument("value", help="airspeed setpoint (number >= 0)")
    p.add_argument("--unit", default="m/s", choices=UNITS, help="unit of VALUE (default m/s)")
    p.add_argument("--ack-timeout", type=cli.positive_float, default=cli.DEFAULT_ACK_TIMEOUT_S,
                   metavar="S", help="seconds to wait for the COMMAND_ACK")
    cli.add_link_arguments(p)
    return p


def main(argv: list[str] | None = None, connect=None) -> int:
    try:
        args = cli.parse(build_parser(), argv)
        speed_m_s = parse_speed_m_s(args.value, args.unit)
    except (cli.UsageError, ValueError) as exc:
        return cli.usage_error(PROG, exc)

    def body(link) -> int:
        ack = acks.run_command(link, mavlink.MAV_CMD_DO_CHANGE_SPEED,
                               change_speed_params(speed_m_s), args.ack_timeout)
        line = format_ack(speed_m_s, ack)
        if ack.accepted:
            print(line)
            return cli.EXIT_OK
        return cli.fail(PROG, line)

    return cli.with_link(PROG, args, body, connect)


if __name__ == "__main__":
    sys.exit(main())
