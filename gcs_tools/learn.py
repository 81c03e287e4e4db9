"""``hfa-gcs learn [--timeout S] [--autotune]``: run a learning episode and show the gain.

Default: MAV_CMD_USER_1 (31010), the long-running learn. The vehicle answers IN_PROGRESS acks
with ``progress`` 0..100 while it learns and exactly one final ack (ACCEPTED: gain applied,
FAILED: rejected or stopped); the bar follows those acks and prints STATUSTEXT events above it.
``--autotune`` sends MAV_CMD_DO_AUTOTUNE_ENABLE (p1 = 1), which is acked at once; the end is
then judged from the LRN_PHASE named value (or the mode leaving AUTOTUNE and IRL_STATUS).
Afterwards the learned gain parameters ``IRL_K{row}_{col}`` are read and printed as the 2 x 8
matrix K (rows: inputs, columns: augmented states) with ``IRL_STATUS``/``IRL_ITERS``/``IRL_ERR``.

A timeout or Ctrl-C stops the run (DO_AUTOTUNE_ENABLE p1 = 0) and exits 1 / 130.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field

from gcs_tools import acks, cli, params
from gcs_tools.protocol import (
    ACTIVE_PHASES,
    ARDUPLANE_MODES,
    CMD_LEARN,
    DIAGNOSTIC_PARAMS,
    GAIN_COLS,
    GAIN_PARAMS,
    GAIN_ROWS,
    NV_LEARN_PHASE,
    NV_LEARN_PROGRESS,
    PARAM_ERR,
    PARAM_ITERS,
    PARAM_K_VALID,
    PARAM_STATUS,
    PHASE_APPLIED,
    PHASE_REJECTED,
    gain_param,
    mavlink,
    phase_name,
    result_name,
    text_of,
)

PROG = "hfa-gcs learn"
DEFAULT_TIMEOUT_S = 900.0
ACK_SILENCE_S = 3.0  # no ack for this long while running: ask IRL_STATUS (a lost final ack)
BAR_WIDTH = 30
AUTOTUNE_MODE = ARDUPLANE_MODES["AUTOTUNE"]


@dataclass
class LearnTracker:
    """Follows one learning run from the messages it sees (pure: messages and times in).

    ``ack_command`` is the long-running command whose acks decide the end (MAV_CMD_USER_1), or
    None (``--autotune``): then the LRN_PHASE named value and the heartbeat's mode decide.
    """

    ack_command: int | None
    source_system: int
    source_component: int
    started_s: float
    progress_pct: float = 0.0
    phase: int | None = None
    seen_active: bool = False
    seen_autotune_mode: bool = False
    done: bool = False
    success: bool | None = None  # None with done: outcome unknown (ask IRL_STATUS)
    final_result: int | None = None
    reason: str = ""
    last_ack_s: float = 0.0
    texts: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.last_ack_s = self.started_s

    def feed(self, msg, now_s: float) -> list[str]:
        """Update from one message; return the STATUSTEXT lines it carried (to show them)."""
        kind = msg.get_type()
        if kind == "STATUSTEXT":
            text = text_of(msg.text).strip()
            self.texts.append(text)
            if msg.severity <= mavlink.MAV_SEVERITY_WARNING:
                self.reason = text
            return [text]
        if self.done:
            return []
        if kind == "COMMAND_ACK" and self.ack_command is not None and acks.is_ack_for(
                msg, self.ack_command, self.source_system, self.source_component):
            self.last_ack_s = now_s
            if msg.result == mavlink.MAV_RESULT_IN_PROGRESS:
                self.seen_active = True
                if msg.progress <= 100:  # 255: unknown
                    self.progress_pct = max(self.progress_pct, float(msg.progress))
            else:
                self._finish(msg.result == mavlink.MAV_RESULT_ACCEPTED, msg.result)
        elif kind == "NAMED_VALUE_FLOAT":
            self._named_value(text_of(msg.name), msg.value)
        elif kind == "HEARTBEAT" and self.ack_command is None:
            if msg.custom_mode == AUTOTUNE_MODE:
                self.seen_autotune_mode = True
            elif self.seen_autotune_mode and not self.done:
                self.done = True  # left AUTOTUNE: ended, outcome from IRL_STATUS
        return []

    def _named_value(self, name: str, value: float) -> None:
        if not math.isfinite(value):
            return
        if name == NV_LEARN_PHASE:
            self.phase = int(round(value))
            if self.phase in ACTIVE_PHASES:
                self.seen_active = True
            elif self.ack_command is None and self.seen_active and self.phase in (
                    PHASE_APPLIED, PHASE_REJECTED):
                self._finish(self.phase == PHASE_APPLIED, None)
        elif name == NV_LEARN_PROGRESS and self.ack_command is None and self.seen_active:
            self.progress_pct = max(self.progress_pct, min(100.0, max(0.0, 100.0 * value)))

    def _finish(self, success: bool, result: int | None) -> None:
        self.done = True
        self.success = success
        self.final_result = result
        if success:
            self.progress_pct = 100.0

    def ack_silent(self, now_s: float) -> bool:
        """True when the acks stopped while running (time to check IRL_STATUS)."""
        return (self.ack_command is not None and self.seen_active and not self.done
                and now_s - self.last_ack_s > ACK_SILENCE_S)

    def apply_status(self, status: int) -> None:
        """Conclude from an IRL_STATUS read (after the acks went silent or the mode changed)."""
        if status in (PHASE_APPLIED, PHASE_REJECTED):
            self._finish(status == PHASE_APPLIED, None)
            if not self.reason and status == PHASE_REJECTED:
                self.reason = "IRL_STATUS says rejected"

    def outcome_text(self) -> str:
        name = result_name(self.final_result) if self.final_result is not None else (
            "APPLIED" if self.success else "REJECTED" if self.success is False else "UNKNOWN")
        return f"{name}: {self.reason}" if (self.reason and not self.success) else name


def format_bar(progress_pct: float, phase: int | None, elapsed_s: float,
               width: int = BAR_WIDTH) -> str:
    """``[##########--------------------]  33%  exciting   1.0 s``."""
    pct = min(100.0, max(0.0, progress_pct if math.isfinite(progress_pct) else 0.0))
    filled = int(round(width * pct / 100.0))
    return (f"[{'#' * filled}{'-' * (width - filled)}] {pct:3.0f}%  {phase_name(phase):<14s}"
            f" {elapsed_s:6.1f} s")


def gain_matrix(values: dict[str, float]) -> list[list[float]] | None:
    """The 2 x 8 K from ``{IRL_Kr_c: value}``; None if any entry is missing."""
    if any(name not in values for name in GAIN_PARAMS):
        return None
    return [[float(values[gain_param(r, c)]) for c in range(len(GAIN_COLS))]
            for r in range(len(GAIN_ROWS))]


def format_matrix(k: list[list[float]]) -> list[str]:
    """K as a labelled table: a header of state names, one row per input."""
    lines = [" " * 10 + "".join(f"{c:>12s}" for c in GAIN_COLS)]
    for label, row in zip(GAIN_ROWS, k, strict=True):
        lines.append(f"{label:<10s}" + "".join(f"{v:12.5g}" for v in row))
    return lines


def format_diagnostics(values: dict[str, float]) -> str:
    """``IRL_STATUS 4 (applied)  IRL_ITERS 6  IRL_ERR 1.4e-08  IRL_K_VALID 1``."""
    parts = []
    if PARAM_STATUS in values:
        s = int(values[PARAM_STATUS])
        parts.append(f"{PARAM_STATUS} {s} ({phase_name(s)})")
    if PARAM_ITERS in values:
        parts.append(f"{PARAM_ITERS} {int(values[PARAM_ITERS])}")
    if PARAM_ERR in values:
        parts.append(f"{PARAM_ERR} {values[PARAM_ERR]:.3g}")
    if PARAM_K_VALID in values:
        parts.append(f"{PARAM_K_VALID} {int(values[PARAM_K_VALID])}")
    return "  ".join(parts) if parts else "no learning diagnostics (IRL_*) on this vehicle"


class ProgressDisplay:
    """The bar on one redrawn line on a TTY; a line per change (10 % steps, phase) otherwise."""

    def __init__(self, stream, is_tty: bool):
        self.stream = stream
        self.is_tty = is_tty
        self._last: tuple[int, int | None] | None = None
        self._bar_shown = False
        self._last_line = ""

    def text(self, line: str) -> None:
        self._clear()
        print(f"  {line}", file=self.stream, flush=True)

    def bar(self, tracker: LearnTracker, now_s: float) -> None:
        line = format_bar(tracker.progress_pct, tracker.phase, now_s - tracker.started_s)
        if self.is_tty:
            if self._bar_shown and line == self._last_line:
                return  # the line changes at most every 0.1 s (elapsed), so <= 10 redraws/s
            self._last_line = line
            self.stream.write("\r\x1b[K" + line)
            self.stream.flush()
            self._bar_shown = True
            return
        key = (int(tracker.progress_pct // 10), tracker.phase)
        if key != self._last:
            self._last = key
            print(line, file=self.stream, flush=True)

    def _clear(self) -> None:
        if self.is_tty and self._bar_shown:
            self.stream.write("\r\x1b[K")
            self._bar_shown = False

    def end(self) -> None:
        if self.is_tty and self._bar_shown:
            self.stream.write("\n")
            self.stream.flush()
            self._bar_shown = False


STEADY_RETRY_S = 2.0
"""While the vehicle refuses with "not steady", ask again this often (within --timeout)."""
STEADY_NOTE_S = 10.0


# --- command line ----------------------------------------------------------------------------
def build_parser():
    p = cli.parser(PROG, __doc__.splitlines()[0])
    p.add_argument("--timeout", type=cli.positive_float, default=DEFAULT_TIMEOUT_S, metavar="S",
                   help="give up (and stop learning) after S seconds (default %(default)g)")
    p.add_argument("--autotune", action="store_true",
                   help="start with DO_AUTOTUNE_ENABLE instead of the long-running MAV_CMD_USER_1")
    p.add_argument("--ack-timeout", type=cli.positive_float, default=cli.DEFAULT_ACK_TIMEOUT_S,
                   metavar="S", help="seconds to wait for the first COMMAND_ACK")
    cli.add_link_arguments(p)
    return p


def _stop(link, display: ProgressDisplay) -> None:
    ack = acks.run_command(link, mavlink.MAV_CMD_DO_AUTOTUNE_ENABLE, (0.0,), 2.0)
    display.text(f"stop learning (DO_AUTOTUNE_ENABLE 0): {ack.describe()}")


def _status(link) -> int | None:
    p = params.read_params(link, [PARAM_STATUS], 1.5).get(PARAM_STATUS)
    return None if p is None else int(p.value)


def run(link, args, out=None) -> int:
    out = out or sys.stdout
    display = ProgressDisplay(out, out.isatty())
    t0 = link.clock()
    command = mavlink.MAV_CMD_DO_AUTOTUNE_ENABLE if args.autotune else CMD_LEARN
    tracker = LearnTracker(None if args.autotune else CMD_LEARN, link.source_system,
                           link.source_component, t0)
    print(f"learning on system {link.target_system} with {acks.command_name(command)}",
          file=out, flush=True)

    def seen(msg) -> None:
        for line in tracker.feed(msg, link.clock()):
            display.text(line)

    first = acks.run_command(link, command, (1.0,), args.ack_timeout, on_message=seen)
    # An autopilot that is not steady yet (just started, just moved, a setpoint change) says
    # so and refuses; waiting for it is what a user would do by hand.
    said = -math.inf
    while (first.result == mavlink.MAV_RESULT_DENIED and "not steady" in first.reason
           and link.clock() - t0 + STEADY_RETRY_S < args.timeout):
        if link.clock() - said >= STEADY_NOTE_S:
            display.text(f"waiting for steady flight ({first.reason})")
            said = link.clock()
        until = link.clock() + STEADY_RETRY_S
        while link.clock() < until:
            msg = link.recv(min(0.25, max(until - link.clock(), 0.0)))
            if msg is not None and msg.get_type() == "STATUSTEXT":
                display.text(text_of(msg.text).strip())
        # a fresh tracker: the refused attempt's ack is not the run's result
        tracker = LearnTracker(None if args.autotune else CMD_LEARN, link.source_system,
                               link.source_component, t0)
        first = acks.run_command(link, command, (1.0,), args.ack_timeout, on_message=seen)
    if first.result is None or not (first.accepted or first.in_progress):
        return cli.fail(PROG, f"learning not started: {first.describe()}")
    if args.autotune:
        display.text(f"DO_AUTOTUNE_ENABLE: {first.describe()}")
    else:
        tracker.seen_active = True
        tracker.progress_pct = float(first.progress) if first.progress <= 100 else 0.0
    try:
        while not tracker.done:
            now = link.clock()
            if now - t0 > args.timeout:
                display.end()
                _stop(link, display)
                display.end()
                return cli.fail(PROG, f"no result within {args.timeout:g} s (learning stopped)")
            display.bar(tracker, now)
            msg = link.recv(0.25)
            if msg is not None:
                seen(msg)
            if tracker.ack_silent(link.clock()) or (tracker.done and tracker.success is None):
                status = _status(link)
                tracker.last_ack_s = link.clock()
                if status is not None:
                    tracker.apply_status(status)
                    if tracker.done and args.autotune is False:
                        display.text(f"final ack missing; {PARAM_STATUS} = {status}")
    except KeyboardInterrupt:
        display.end()
        _stop(link, display)
        raise
    display.bar(tracker, link.clock())
    display.end()
    print(f"learning finished: {tracker.outcome_text()} ({link.clock() - t0:.1f} s)", file=out)
    if not tracker.success:
        return cli.fail(PROG, f"learning failed: {tracker.outcome_text()}")
    values = {name: p.value for name, p in
              params.read_params(link, list(GAIN_PARAMS + DIAGNOSTIC_PARAMS), 5.0).items()}
    k = gain_matrix(values)
    if k is None:
        missing = [n for n in GAIN_PARAMS if n not in values]
        return cli.fail(PROG, f"learned gain not readable: {len(missing)} of "
                              f"{len(GAIN_PARAMS)} IRL_K parameters missing")
    print(f"learned gain K ({len(GAIN_ROWS)} x {len(GAIN_COLS)}, parameters IRL_K<row>_<col>):",
          file=out)
    for line in format_matrix(k):
        print(line, file=out)
    print(format_diagnostics(values), file=out, flush=True)
    return cli.EXIT_OK


def main(argv: list[str] | None = None, connect=None) -> int:
    try:
        args = cli.parse(build_parser(), argv)
    except cli.UsageError as exc:
        return cli.usage_error(PROG, exc)
    return cli.with_link(PROG, args, lambda link: run(link, args), connect)


if __name__ == "__main__":
    sys.exit(main())
