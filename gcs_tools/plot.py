"""``hfa-gcs plot --tlog FILE --out FILE.png``: airspeed, setpoint, surfaces, learning phases.

From whatever the tlog holds: airspeed from VFR_HUD; the setpoint and tracking error from the
AS_SP / AS_ERR named values; control surfaces from SERVO_OUTPUT_RAW (channels that move) or from
other NAMED_VALUE_FLOAT names, else pitch (ATTITUDE) and throttle (VFR_HUD) with a note that the
log has no surface data; learning phases shaded from LRN_PHASE, or, without it, the time in
ArduPilot's AUTOTUNE mode from the heartbeats.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

from gcs_tools import cli, tlog
from gcs_tools.protocol import (
    ACTIVE_PHASES,
    ARDUPLANE_MODES,
    M_PER_FT,
    NV_GAIN_VALID,
    NV_LEARN_PHASE,
    NV_LEARN_PROGRESS,
    NV_SETPOINT,
    NV_TRACKING_ERROR,
    PHASE_APPLIED,
    PHASE_REJECTED,
    mavlink,
    phase_name,
    text_of,
)
from gcs_tools.statustext import TextAssembler

PROG = "hfa-gcs plot"
KNOWN_NAMED_VALUES = {NV_SETPOINT, NV_TRACKING_ERROR, NV_LEARN_PHASE, NV_LEARN_PROGRESS,
                      NV_GAIN_VALID}
SERVO_CHANNELS = 16
PHASE_COLORS = {1: "#cccccc", 2: "#ffcc80", 3: "#b39ddb", "AUTOTUNE": "#fff59d"}


@dataclass
class Series:
    t: list[float] = field(default_factory=list)
    v: list[float] = field(default_factory=list)

    def add(self, t: float, v: float) -> None:
        if math.isfinite(v):
            self.t.append(t)
            self.v.append(float(v))

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class FlightData:
    """Time series from a tlog; times in seconds from the first record."""

    airspeed_m_s: Series = field(default_factory=Series)
    setpoint_m_s: Series = field(default_factory=Series)
    error_m_s: Series = field(default_factory=Series)
    pitch_deg: Series = field(default_factory=Series)
    throttle_pct: Series = field(default_factory=Series)
    servos_us: dict[int, Series] = field(default_factory=dict)
    other_values: dict[str, Series] = field(default_factory=dict)
    phase: Series = field(default_factory=Series)
    autotune: Series = field(default_factory=Series)  # 1 in AUTOTUNE (ArduPilot), else 0
    events: list[tuple[float, str]] = field(default_factory=list)  # STATUSTEXT
    duration_s: float = 0.0

    def moving_servos(self) -> dict[int, Series]:
        return {ch: s for ch, s in self.servos_us.items() if len(s) and max(s.v) != min(s.v)}


def extract(records: list[tuple[float, object]]) -> FlightData:
    """Sort the messages of a tlog into series (pure)."""
    d = FlightData()
    if not records:
        return d
    t0 = records[0][0]
    texts = TextAssembler()  # a long STATUSTEXT is logged as its chunks
    for t_abs, msg in records:
        t = t_abs - t0
        d.duration_s = max(d.duration_s, t)
        kind = msg.get_type()
        if kind == "VFR_HUD":
            d.airspeed_m_s.add(t, msg.airspeed)
            d.throttle_pct.add(t, msg.throttle)
        elif kind == "ATTITUDE":
            d.pitch_deg.add(t, math.degrees(msg.pitch))
        elif kind == "NAMED_VALUE_FLOAT":
            name = text_of(msg.name)
            target = {NV_SETPOINT: d.setpoint_m_s, NV_TRACKING_ERROR: d.error_m_s,
                      NV_LEARN_PHASE: d.phase}.get(name)
            if target is None and name not in KNOWN_NAMED_VALUES:
                target = d.other_values.setdefault(name, Series())
            if target is not None:
                target.add(t, msg.value)
        elif kind == "SERVO_OUTPUT_RAW":
            for ch in range(1, SERVO_CHANNELS + 1):
                raw = getattr(msg, f"servo{ch}_raw", 0)
                if raw:
                    d.servos_us.setdefault(ch, Series()).add(t, raw)
        elif kind == "HEARTBEAT" and msg.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA \
                and msg.type not in (mavlink.MAV_TYPE_GCS,):
            d.autotune.add(t, 1.0 if msg.custom_mode == ARDUPLANE_MODES["AUTOTUNE"] else 0.0)
        elif kind == "STATUSTEXT":
            d.events.extend((t, text_of(m.text).strip()) for m in texts.feed(msg, t))
    d.events.extend((d.duration_s, text_of(m.text).strip()) for m in texts.flush())
    return d


def intervals(s: Series, active, end_s: float) -> list[tuple[float, float, object]]:
    """Contiguous runs where ``active(value)`` holds: (start, end, value) per run.

    A run starts at the first sample with an active value and ends at the next sample with a
    different value (or ``end_s``), so each sample holds until the next one (zero-order hold).
    """
    out: list[tuple[float, float, object]] = []
    start: float | None = None
    current = None
    for t, v in zip(s.t, s.v, strict=True):
        key = int(round(v))
        if start is not None and key != current:
            out.append((start, t, current))
            start = None
        if start is None and active(key):
            start, current = t, key
    if start is not None:
        out.append((start, max(end_s, start), current))
    return out


def learning_intervals(d: FlightData) -> list[tuple[float, float, object]]:
    """Active learning phases from LRN_PHASE; else AUTOTUNE spans from the heartbeats."""
    if len(d.phase):
        return intervals(d.phase, lambda k: k in ACTIVE_PHASES, d.duration_s)
    return [(a, b, "AUTOTUNE") for a, b, _ in intervals(d.autotune, lambda k: k == 1,
                                                         d.duration_s)]


def learning_runs(d: FlightData) -> int:
    """How many learning runs the log shows (contiguous spans of any active phase)."""
    if not len(d.phase):
        return len(learning_intervals(d))
    active = Series(d.phase.t, [1.0 if int(round(v)) in ACTIVE_PHASES else 0.0
                                for v in d.phase.v])
    return len(intervals(active, lambda k: k == 1, d.duration_s))


def learning_results(d: FlightData) -> list[tuple[float, str]]:
    """Times a run ended applied / rejected (first sample of each such LRN_PHASE run)."""
    done = intervals(d.phase, lambda k: k in (PHASE_APPLIED, PHASE_REJECTED), d.duration_s)
    return [(a, phase_name(k)) for a, _, k in done]


OUTLIER_SPAN_RATIO = 10.0  # full range > 10x the 1..99 % range: zoom on the bulk of the data


def robust_limits(values: list[float]) -> tuple[float, float, int] | None:
    """Y limits that keep a diverging sample from flattening the rest of the plot.

    None when the data fit as they are; else (low, high, samples outside), where low/high
    are the 1st and 99th percentiles padded by 10 % of their span (at least 0.5 units).
    """
    import numpy as np

    if len(values) < 10:
        return None
    v = np.asarray(values, dtype=float)
    lo, hi = np.percentile(v, [1.0, 99.0])
    full = float(v.max() - v.min())
    span = float(hi - lo)
    if full <= OUTLIER_SPAN_RATIO * max(span, 1e-9):
        return None
    pad = max(0.1 * span, 0.5)
    low, high = float(lo) - pad, float(hi) + pad
    return low, high, int(np.count_nonzero((v < low) | (v > high)))


def _zoom(ax, series: list[Series], what: str, notes: list[str]) -> None:
    values = [x for s in series for x in s.v]
    lim = robust_limits(values)
    if lim is not None:
        ax.set_ylim(lim[0], lim[1])
        notes.append(f"{what}: {lim[2]} samples outside the plotted range "
                     f"(min {min(values):.4g}, max {max(values):.4g})")


def render(d: FlightData, out_path: str, title: str) -> list[str]:
    """Write the PNG; returns notes about what was (not) in the log."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    notes: list[str] = []
    fig, axes = plt.subplots(3, 1, figsize=(11, 8.5), sharex=True)
    ax_v, ax_s, ax_e = axes
    if len(d.airspeed_m_s):
        ax_v.plot(d.airspeed_m_s.t, d.airspeed_m_s.v, label="airspeed (VFR_HUD)", lw=1.4)
    else:
        notes.append("no VFR_HUD airspeed")
    if len(d.setpoint_m_s):
        ax_v.step(d.setpoint_m_s.t, d.setpoint_m_s.v, where="post", ls="--",
                  label="setpoint (AS_SP)", lw=1.2)
    else:
        notes.append("no AS_SP setpoint")
    ax_v.set_ylabel("airspeed, m/s")
    _zoom(ax_v, [d.airspeed_m_s, d.setpoint_m_s], "airspeed", notes)
    sec = ax_v.secondary_yaxis("right", functions=(lambda v: v / M_PER_FT,
                                                   lambda v: v * M_PER_FT))
    sec.set_ylabel("ft/s")

    servos = d.moving_servos()
    if servos:
        for ch, s in sorted(servos.items()):
            ax_s.plot(s.t, s.v, label=f"servo {ch}", lw=1.0)
        ax_s.set_ylabel("SERVO_OUTPUT_RAW, us")
        _zoom(ax_s, list(servos.values()), "servos", notes)
    elif d.other_values:
        for name, s in sorted(d.other_values.items()):
            ax_s.plot(s.t, s.v, label=name, lw=1.0)
        ax_s.set_ylabel("named values")
        _zoom(ax_s, list(d.other_values.values()), "named values", notes)
    else:
        notes.append("no control-surface data (no SERVO_OUTPUT_RAW); pitch and throttle shown")
        if len(d.pitch_deg):
            ax_s.plot(d.pitch_deg.t, d.pitch_deg.v, label="pitch, deg (ATTITUDE)", lw=1.0)
        if len(d.throttle_pct):
            ax_s.plot(d.throttle_pct.t, d.throttle_pct.v, label="throttle, % (VFR_HUD)", lw=1.0)
        ax_s.set_ylabel("pitch deg / throttle %")
        _zoom(ax_s, [d.pitch_deg, d.throttle_pct], "pitch/throttle", notes)
        ax_s.set_title("no control-surface data in this log", fontsize=9, loc="right")

    if len(d.error_m_s):
        ax_e.plot(d.error_m_s.t, d.error_m_s.v, label="tracking error (AS_ERR)", lw=1.0,
                  color="tab:red")
        _zoom(ax_e, [d.error_m_s], "tracking error", notes)
    ax_e.axhline(0.0, color="k", lw=0.5)
    ax_e.set_ylabel("setpoint - airspeed, m/s")
    ax_e.set_xlabel("time since log start, s")

    spans = learning_intervals(d)
    if not spans:
        notes.append("no learning phase in this log")
    labelled: set[object] = set()
    for a, b, k in spans:
        label = None if k in labelled else (f"learning: {phase_name(k)}" if k != "AUTOTUNE"
                                            else "AUTOTUNE mode")
        labelled.add(k)
        for i, ax in enumerate(axes):
            ax.axvspan(a, b, color=PHASE_COLORS.get(k, "#eeeeee"), alpha=0.6, lw=0,
                       label=label if i == 0 else None)
    for t, what in learning_results(d):
        for ax in axes:
            ax.axvline(t, color="green" if what == "applied" else "red", lw=0.8, ls=":")
        ax_v.annotate(f"gain {what}", (t, 1.0), xycoords=("data", "axes fraction"),
                      fontsize=8, ha="left", va="top")
    for ax in axes:
        ax.grid(True, lw=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out_path, dpi=100)
    plt.close(fig)
    return notes


def build_parser():
    p = cli.parser(PROG, __doc__.splitlines()[0])
    p.add_argument("--tlog", required=True, metavar="FILE", help="tlog to read")
    p.add_argument("--out", required=True, metavar="FILE.png", help="PNG to write")
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = cli.parse(build_parser(), argv)
        if not args.out.lower().endswith(".png"):
            raise ValueError(f"--out {args.out!r} must end in .png")
        data = Path(args.tlog).read_bytes()
    except (cli.UsageError, ValueError) as exc:
        return cli.usage_error(PROG, exc)
    except OSError as exc:
        return cli.usage_error(PROG, f"cannot read {args.tlog}: {exc.strerror}")
    records = tlog.read(data)
    if not records:
        return cli.fail(PROG, f"{args.tlog}: no MAVLink messages")
    d = extract(records)
    try:
        notes = render(d, args.out, f"{Path(args.tlog).name}: {d.duration_s:.1f} s, "
                                    f"{len(records)} messages")
    except OSError as exc:
        return cli.fail(PROG, f"cannot write {args.out}: {exc.strerror}")
    print(f"wrote {args.out} ({d.duration_s:.1f} s, {len(records)} messages, "
          f"{learning_runs(d)} learning runs)")
    for note in notes:
        print(f"  note: {note}")
    return cli.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
