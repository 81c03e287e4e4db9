"""``hfa-gcs watch [--seconds S] [--once]``: a live telemetry view.

Shows mode, airspeed (m/s and ft/s), setpoint, tracking error, learning phase and progress,
pitch and altitude, from HEARTBEAT, VFR_HUD, ATTITUDE, GLOBAL_POSITION_INT, NAMED_VALUE_FLOAT
and STATUSTEXT. On a terminal the panel is redrawn in place (ANSI cursor moves) at 4 Hz;
otherwise one line per update (2 Hz). ``--once`` prints one panel as soon as the airspeed is
known (or after 3 s) and exits.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, replace

from gcs_tools import cli
from gcs_tools.protocol import (
    NV_LEARN_PHASE,
    NV_LEARN_PROGRESS,
    NV_SETPOINT,
    NV_TRACKING_ERROR,
    ft_s_from_m_s,
    mavlink,
    mode_name,
    phase_name,
    text_of,
)

PROG = "hfa-gcs watch"
TTY_PERIOD_S = 0.25
LINE_PERIOD_S = 0.5
ONCE_WAIT_S = 3.0


@dataclass(frozen=True)
class Telemetry:
    """What the view shows; None where the vehicle has not said yet."""

    mode: str | None = None
    armed: bool | None = None
    airspeed_m_s: float | None = None
    setpoint_m_s: float | None = None
    tracking_error_m_s: float | None = None
    learn_phase: int | None = None
    learn_progress: float | None = None  # 0..1
    pitch_rad: float | None = None
    altitude_m: float | None = None
    last_text: str | None = None
    messages: int = 0


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def update(t: Telemetry, msg) -> Telemetry:
    """The view after one message (pure)."""
    kind = msg.get_type()
    t = replace(t, messages=t.messages + 1)
    if kind == "HEARTBEAT":
        armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        return replace(t, mode=mode_name(msg.autopilot, msg.custom_mode), armed=armed)
    if kind == "VFR_HUD":
        return replace(t, airspeed_m_s=_finite(msg.airspeed), altitude_m=_finite(msg.alt))
    if kind == "ATTITUDE":
        return replace(t, pitch_rad=_finite(msg.pitch))
    if kind == "GLOBAL_POSITION_INT":
        return replace(t, altitude_m=msg.alt / 1000.0)
    if kind == "STATUSTEXT":
        return replace(t, last_text=text_of(msg.text).strip())
    if kind == "NAMED_VALUE_FLOAT":
        name, v = text_of(msg.name), _finite(msg.value)
        if name == NV_SETPOINT:
            return replace(t, setpoint_m_s=v)
        if name == NV_TRACKING_ERROR:
            return replace(t, tracking_error_m_s=v)
        if name == NV_LEARN_PHASE:
            return replace(t, learn_phase=None if v is None else int(round(v)))
        if name == NV_LEARN_PROGRESS:
            return replace(t, learn_progress=v)
    return t


def once_complete(t: Telemetry) -> bool:
    """Everything ``--once`` waits for has arrived (else it prints what it has after 3 s)."""
    return None not in (t.mode, t.airspeed_m_s, t.pitch_rad, t.altitude_m, t.setpoint_m_s,
                        t.tracking_error_m_s, t.learn_phase)


def _num(v: float | None, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def _speed(v_m_s: float | None) -> str:
    if v_m_s is None:
        return "-"
    return f"{v_m_s:7.2f} m/s {ft_s_from_m_s(v_m_s):7.2f} ft/s"


def _learning(t: Telemetry) -> str:
    if t.learn_phase is None:
        return "-"
    prog = "" if t.learn_progress is None else f" {100 * t.learn_progress:3.0f}%"
    return f"{phase_name(t.learn_phase)}{prog}"


def format_panel(t: Telemetry) -> list[str]:
    """The multi-line view (fixed number of lines, so it can be redrawn in place)."""
    armed = "" if t.armed is None else (" armed" if t.armed else " disarmed")
    pitch = None if t.pitch_rad is None else math.degrees(t.pitch_rad)
    return [
        f"mode        {t.mode or '-'}{armed}",
        f"airspeed    {_speed(t.airspeed_m_s)}",
        f"setpoint    {_speed(t.setpoint_m_s)}",
        f"track err   {_speed(t.tracking_error_m_s)}",
        f"learning    {_learning(t)}",
        f"pitch       {_num(pitch, '7.2f')} deg",
        f"altitude    {_num(t.altitude_m, '9.1f')} m",
        f"last text   {t.last_text or '-'}",
    ]


def format_line(t: Telemetry, elapsed_s: float) -> str:
    """One line per update, for logs and pipes."""
    pitch = None if t.pitch_rad is None else math.degrees(t.pitch_rad)
    ft = None if t.airspeed_m_s is None else ft_s_from_m_s(t.airspeed_m_s)
    return (f"t={elapsed_s:7.2f}s mode={t.mode or '-'} V={_num(t.airspeed_m_s, '.2f')}m/s"
            f" ({_num(ft, '.2f')}ft/s) sp={_num(t.setpoint_m_s, '.2f')}"
            f" err={_num(t.tracking_error_m_s, '+.3f')} learn={_learning(t).replace(' ', '')}"
            f" pitch={_num(pitch, '.2f')}deg alt={_num(t.altitude_m, '.1f')}m")


class Screen:
    """Redraws a fixed-height panel in place on a TTY (cursor up N lines, clear, print)."""

    def __init__(self, stream):
        self.stream = stream
        self._height = 0

    def draw(self, lines: list[str]) -> None:
        if self._height:
            self.stream.write(f"\x1b[{self._height}F")
        self.stream.write("".join(f"\x1b[2K{line}\n" for line in lines))
        self.stream.flush()
        self._height = len(lines)


def build_parser():
    p = cli.parser(PROG, __doc__.splitlines()[0])
    p.add_argument("--seconds", type=cli.positive_float, default=None, metavar="S",
                   help="stop after S seconds (default: until Ctrl-C)")
    p.add_argument("--once", action="store_true", help="print one view and exit")
    cli.add_link_arguments(p)
    return p


def run(link, args, out=None) -> int:
    out = out or sys.stdout
    tty = out.isatty()
    t = update(Telemetry(), link.heartbeat)
    t0 = link.clock()
    if args.once:
        while link.clock() - t0 < ONCE_WAIT_S and not once_complete(t):
            msg = link.recv(0.2)
            if msg is not None:
                t = update(t, msg)
        for line in format_panel(t):
            print(line, file=out)
        return cli.EXIT_OK
    screen = Screen(out)
    period = TTY_PERIOD_S if tty else LINE_PERIOD_S
    next_draw = t0 + period
    seen_at_draw = -1
    try:
        while args.seconds is None or link.clock() - t0 < args.seconds:
            msg = link.recv(max(0.0, next_draw - link.clock()))
            if msg is not None:
                t = update(t, msg)
            now = link.clock()
            if now >= next_draw:
                next_draw = now + period
                if tty:
                    screen.draw(format_panel(t))
                elif t.messages != seen_at_draw:
                    print(format_line(t, now - t0), file=out, flush=True)
                seen_at_draw = t.messages
    except KeyboardInterrupt:
        pass  # Ctrl-C is how an open-ended watch ends
    return cli.EXIT_OK


def main(argv: list[str] | None = None, connect=None) -> int:
    try:
        args = cli.parse(build_parser(), argv)
    except cli.UsageError as exc:
        return cli.usage_error(PROG, exc)
    return cli.with_link(PROG, args, lambda link: run(link, args), connect)


if __name__ == "__main__":
    sys.exit(main())
