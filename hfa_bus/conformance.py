"""Conformance checker: does a live device speak the bus contract of one vehicle?

``python -m hfa_bus check --vehicle NAME [--seconds S]`` watches a device (the
simulated plant, the replay stub, or a real device bridge) for ``S`` seconds of
wall time and checks, against :mod:`hfa_bus.messages`:

============  ======================================================================
check         passes when
============  ======================================================================
sensors       at least ``min_samples`` valid ``Sensors`` arrived
layout        no payload on the sensors, sensor burst or status key was rejected by the decoder
              (the :class:`~hfa_bus.codec.DecodeReason` of each drop is reported)
rate          real time: wall rate r = (n - 1) / (t_last - t_first) within
              ``rate_tolerance`` of the rate the device announces in ``PlantStatus``
              (speed_factor / sensor period), or of ``expect_hz`` when given
jitter        p99 of |dt_i - 1/r_expected| over wall inter-arrival times dt_i is at
              most ``max_jitter_s``
steps         each step is the previous + 1 (gaps at most ``max_gap_fraction`` of the
              steps; a restart at 0 is a reset, not an error) and the simulation time
              advances by (step difference) x sensor period
values        ``valid_mask`` matches ``measurement_mode``; every valid signal and
              every actuator field is finite and inside its documented range
liveliness    the token ``alive/<role>`` was seen, never lost, and alive at the end
status        ``PlantStatus`` arrived (a warning only: a device may not publish it)
============  ======================================================================

:class:`ConformanceMonitor` is pure (arrival times are passed in), so the rules
are unit-tested on synthetic streams; :func:`watch` is the edge that wires it to
a :class:`~hfa_bus.transport.Bus` and a clock.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from hfa_bus.codec import DecodeError, DecodeReason, DropCounter, decode
from hfa_bus.keys import ROLE_PLANT, Keys
from hfa_bus.messages import (
    ACTUATOR_FIELDS,
    ACTUATOR_RATE_FIELDS,
    FULL_STATE_VALID,
    LAYOUT_MAJOR,
    LAYOUT_MINOR,
    OUTPUT_ONLY_VALID,
    STATE_DERIVATIVE_FIELDS,
    STATE_FIELDS,
    MeasurementMode,
    PlantStatus,
    SensorBurst,
    Sensors,
    SyncMode,
    spec,
)
from hfa_bus.transport import Bus

PASS, WARN, FAIL = "PASS", "WARN", "FAIL"

_RANGES = {f.name: (f.lo, f.hi, f.unit) for f in spec(Sensors).body if f.is_float}
_ALWAYS_VALID = ACTUATOR_FIELDS + ACTUATOR_RATE_FIELDS
_EXPECTED_MASK = {MeasurementMode.FULL_STATE: FULL_STATE_VALID,
                  MeasurementMode.OUTPUT_ONLY: OUTPUT_ONLY_VALID}


@dataclass(frozen=True)
class CheckLimits:
    """Pass/fail thresholds (validated at construction).

    Parameters
    ----------
    rate_tolerance
        Allowed relative error of the wall sensor rate (0.1 = +-10 %).
    max_jitter_s
        Allowed p99 of |inter-arrival time - nominal period|, s. The default 30 ms
        leaves room for a loaded 2-core machine (``time.sleep(0.010)`` wakes up to
        13 ms late at p99 there) while a 2x rate error still fails the rate check.
    max_gap_fraction
        Allowed missing steps / expected steps (real-time delivery may drop samples).
    min_samples
        Fewer valid Sensors than this fails the check.
    expect_hz
        Expected wall rate, Hz; overrides what ``PlantStatus`` announces.
    """

    rate_tolerance: float = 0.10
    max_jitter_s: float = 0.030
    max_gap_fraction: float = 0.02
    min_samples: int = 10
    expect_hz: float | None = None

    def __post_init__(self) -> None:
        if not 0 < self.rate_tolerance < 1:
            raise ValueError(f"rate tolerance must be in (0, 1), got {self.rate_tolerance}")
        if not (math.isfinite(self.max_jitter_s) and self.max_jitter_s > 0):
            raise ValueError(f"max jitter must be positive, got {self.max_jitter_s}")
        if not 0 <= self.max_gap_fraction < 1:
            raise ValueError(f"max gap fraction must be in [0, 1), got {self.max_gap_fraction}")
        if self.min_samples < 2:
            raise ValueError(f"min samples must be >= 2, got {self.min_samples}")
        if self.expect_hz is not None and not (math.isfinite(self.expect_hz)
                                               and self.expect_hz > 0):
            raise ValueError(f"expected rate must be positive, got {self.expect_hz}")


@dataclass(frozen=True)
class Finding:
    """One line of the report: ``severity`` is PASS, WARN or FAIL."""

    severity: str
    check: str
    message: str

    def line(self) -> str:
        return f"{self.severity} {self.check}: {self.message}"


@dataclass
class Report:
    """What :meth:`ConformanceMonitor.report` concluded; ``stats`` holds the measured numbers."""

    findings: list[Finding]
    stats: dict[str, float] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(f.severity != FAIL for f in self.findings)

    def failures(self) -> list[Finding]:
        return [f for f in self.findings if f.severity == FAIL]

    def text(self) -> str:
        verdict = "conforms" if self.passed else f"does NOT conform ({len(self.failures())} "\
                  "failed checks)"
        return "\n".join([f.line() for f in self.findings] + [f"device {verdict}"])


def _percentile(values: list[float], q: float) -> float:
    """The q-quantile (0..1) by the nearest-rank rule (no interpolation)."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, math.ceil(q * len(ordered)) - 1))]


class ConformanceMonitor:
    """Accumulates what a device publishes and judges it; thread safe, no clock of its own.

    Feed it raw payloads with their wall arrival time (s, any monotonic origin):
    :meth:`on_sensors`, :meth:`on_status`, :meth:`on_liveliness`; then call
    :meth:`report` with the wall time at which watching ended.
    """

    def __init__(self, keys: Keys, limits: CheckLimits | None = None,
                 role: str = ROLE_PLANT) -> None:
        self.keys = keys
        self.limits = limits or CheckLimits()
        self.role = role
        self._lock = threading.Lock()
        self.sensor_drops = DropCounter(keys.sensors)
        self.status_drops = DropCounter(keys.plant_status)
        self.burst_drops = DropCounter(keys.sensor_burst)
        self._first_detail: dict[tuple[str, DecodeReason], str] = {}
        self._arrivals: list[float] = []
        self._steps: list[tuple[int, int]] = []  # (step, time_ns)
        self._value_errors: dict[str, tuple[int, str]] = {}
        self._status: PlantStatus | None = None
        self._status_count = 0
        self._alive = False
        self._seen_alive = False
        self._lost = 0

    # -- inputs -----------------------------------------------------------------------
    def _decode(self, payload: bytes, cls: type, drops: DropCounter, what: str):
        try:
            return decode(payload, cls)
        except DecodeError as exc:
            drops.count(exc.reason, exc.detail)
            self._first_detail.setdefault((what, exc.reason), exc.detail)
            return None

    def on_sensors(self, wall_s: float, payload: bytes) -> None:
        """A payload seen on the sensors key at wall time ``wall_s``."""
        with self._lock:
            msg = self._decode(payload, Sensors, self.sensor_drops, "Sensors")
            if msg is None:
                return
            self._arrivals.append(wall_s)
            self._steps.append((msg.step, msg.time_ns))
            self._check_values(msg)

    def on_status(self, wall_s: float, payload: bytes) -> None:
        """A payload seen on the plant status key."""
        with self._lock:
            msg = self._decode(payload, PlantStatus, self.status_drops, "PlantStatus")
            if msg is not None:
                self._status = msg
                self._status_count += 1

    def on_burst(self, wall_s: float, payload: bytes) -> None:
        """A payload on the sensor burst key (optional for devices; checked for layout only)."""
        with self._lock:
            self._decode(payload, SensorBurst, self.burst_drops, "SensorBurst")

    def on_liveliness(self, wall_s: float, alive: bool) -> None:
        """The device's liveliness token appeared (``alive``) or disappeared."""
        with self._lock:
            if alive:
                self._seen_alive = True
            elif self._alive:
                self._lost += 1
            self._alive = alive

    def _value_error(self, name: str, text: str) -> None:
        n, first = self._value_errors.get(name, (0, text))
        self._value_errors[name] = (n + 1, first)

    def _check_values(self, msg: Sensors) -> None:
        expected = _EXPECTED_MASK[msg.measurement_mode]
        if int(msg.valid_mask) != int(expected):
            self._value_error("valid_mask", f"valid_mask=0x{int(msg.valid_mask):x} with "
                              f"{msg.measurement_mode.name} (expected 0x{int(expected):x})")
        mask = int(msg.valid_mask)
        checked = [n for i, n in enumerate(STATE_FIELDS) if mask & (1 << i)]
        checked += [n for i, n in enumerate(STATE_DERIVATIVE_FIELDS) if mask & (1 << i)]
        for name in checked + list(_ALWAYS_VALID):
            value = getattr(msg, name)
            lo, hi, unit = _RANGES[name]
            if not math.isfinite(value):
                self._value_error(name, f"{name}={value} at step {msg.step} (must be finite)")
            elif not lo <= value <= hi:
                self._value_error(name, f"{name}={value:g} {unit} at step {msg.step} outside "
                                  f"[{lo:g}, {hi:g}]")

    # -- verdict ----------------------------------------------------------------------
    def report(self, end_wall_s: float, watched_s: float) -> Report:
        """Judge everything fed so far (``watched_s``: how long the watch lasted)."""
        with self._lock:
            r = Report([])
            n = len(self._arrivals)
            r.stats.update(samples=n, watched_s=watched_s, status_messages=self._status_count)
            self._judge_layout(r)
            if n < self.limits.min_samples:
                r.findings.append(Finding(FAIL, "sensors", (
                    f"{n} valid Sensors on {self.keys.sensors} in {watched_s:g} s (need "
                    f"{self.limits.min_samples}); is the device running, on vehicle "
                    f"{self.keys.vehicle!r}, reachable by the zenoh endpoints given?")))
            else:
                r.findings.append(Finding(PASS, "sensors", f"{n} valid Sensors"))
                self._judge_rate_and_jitter(r)
                self._judge_steps(r)
            self._judge_values(r)
            self._judge_liveliness(r)
            if self._status is None:
                r.findings.append(Finding(WARN, "status", f"no PlantStatus on "
                                  f"{self.keys.plant_status}: rate expectation unknown"))
            else:
                r.findings.append(Finding(PASS, "status", f"{self._status_count} PlantStatus "
                                  f"({self._status.sync_mode.name}, sensor period "
                                  f"{self._status.sensor_period_ns / 1e6:g} ms)"))
            return r

    def _judge_layout(self, r: Report) -> None:
        bad = False
        counters = (("Sensors", self.sensor_drops), ("SensorBurst", self.burst_drops),
                    ("PlantStatus", self.status_drops))
        for what, drops in counters:
            counts = {k: v for k, v in drops.counts.items() if v}
            if not counts:
                continue
            bad = True
            parts = []
            for reason, count in counts.items():
                detail = self._first_detail.get((what, reason), "")
                parts.append(f"{reason.value} x{count}" + (f" (first: {detail})" if detail else ""))
            hint = ""
            if DecodeReason.BAD_VERSION in counts or DecodeReason.BAD_MAGIC in counts:
                hint = (f"; this checker speaks layout {LAYOUT_MAJOR}.{LAYOUT_MINOR} "
                        f"(magic HFA1, key chunk @v{LAYOUT_MAJOR})")
            r.findings.append(Finding(FAIL, "layout", f"{sum(counts.values())} {what} payloads "
                                      f"rejected: {', '.join(parts)}{hint}"))
        r.stats["layout_errors"] = sum(drops.total for _, drops in counters)
        if not bad:
            r.findings.append(Finding(PASS, "layout", "no rejected payloads"))

    def _expected_hz(self) -> tuple[float | None, str]:
        if self.limits.expect_hz is not None:
            return self.limits.expect_hz, "--expect-hz"
        st = self._status
        if st is None:
            return None, "no PlantStatus"
        if st.sync_mode is SyncMode.LOCKSTEP:
            return None, "lockstep: the rate follows the autopilot's answers"
        if st.paused:
            return None, "paused"
        return st.speed_factor * 1e9 / st.sensor_period_ns, "PlantStatus"

    def _judge_rate_and_jitter(self, r: Report) -> None:
        t = self._arrivals
        span = t[-1] - t[0]
        rate = (len(t) - 1) / span if span > 0 else math.inf
        r.stats["rate_hz"] = rate
        expected, source = self._expected_hz()
        dts = [b - a for a, b in zip(t, t[1:], strict=False)]
        if expected is None:
            r.findings.append(Finding(WARN, "rate", f"{rate:.1f} Hz measured; not judged "
                                      f"({source})"))
            nominal = _percentile(dts, 0.5)
        else:
            r.stats["expected_hz"] = expected
            err = rate / expected - 1.0
            sev = PASS if abs(err) <= self.limits.rate_tolerance else FAIL
            r.findings.append(Finding(sev, "rate", (
                f"{rate:.1f} Hz measured, {expected:g} Hz expected ({source}), "
                f"error {100 * err:+.1f} % (allowed +-{100 * self.limits.rate_tolerance:g} %)")))
            nominal = 1.0 / expected
        dev = [abs(dt - nominal) for dt in dts]
        p99 = _percentile(dev, 0.99)
        r.stats.update(jitter_p99_s=p99, jitter_max_s=max(dev),
                       jitter_std_s=math.sqrt(sum(d * d for d in dev) / len(dev)))
        sev = PASS if p99 <= self.limits.max_jitter_s else FAIL
        r.findings.append(Finding(sev, "jitter", (
            f"p99 |dt - {1e3 * nominal:.2f} ms| = {1e3 * p99:.2f} ms, max {1e3 * max(dev):.2f} ms "
            f"(allowed p99 {1e3 * self.limits.max_jitter_s:g} ms)")))

    def _judge_steps(self, r: Report) -> None:
        period_ns = self._status.sensor_period_ns if self._status is not None else None
        gaps = missing = backwards = resets = time_errors = 0
        first_problem = ""
        for (s0, t0), (s1, t1) in zip(self._steps, self._steps[1:], strict=False):
            d = s1 - s0
            if d == 1:
                pass
            elif d > 1:
                gaps += 1
                missing += d - 1
            elif s1 == 0:
                resets += 1
                continue
            else:
                backwards += 1
                first_problem = first_problem or f"step {s0} then {s1}"
                continue
            if period_ns is not None and abs((t1 - t0) - d * period_ns) > period_ns // 100:
                time_errors += 1
                first_problem = first_problem or (
                    f"steps {s0}->{s1}: time advanced {(t1 - t0) / 1e6:g} ms, expected "
                    f"{d * period_ns / 1e6:g} ms")
        span = sum(max(0, s1 - s0) for (s0, _), (s1, _) in zip(self._steps, self._steps[1:],
                                                               strict=False))
        fraction = missing / span if span else 0.0
        r.stats.update(missing_steps=missing, backwards_steps=backwards, resets=resets,
                       time_errors=time_errors)
        text = (f"{missing} missing steps in {gaps} gaps ({100 * fraction:.2f} %, allowed "
                f"{100 * self.limits.max_gap_fraction:g} %), {backwards} repeated or backwards, "
                f"{time_errors} sim-time mismatches, {resets} resets")
        ok = fraction <= self.limits.max_gap_fraction and not backwards and not time_errors
        if first_problem:
            text += f"; first: {first_problem}"
        r.findings.append(Finding(PASS if ok else FAIL, "steps", text))

    def _judge_values(self, r: Report) -> None:
        if not self._value_errors:
            if self._arrivals:
                r.findings.append(Finding(PASS, "values", "valid signals finite and in range"))
            return
        parts = [f"{name} x{n} (first: {first})"
                 for name, (n, first) in sorted(self._value_errors.items())]
        r.findings.append(Finding(FAIL, "values", "; ".join(parts)))

    def _judge_liveliness(self, r: Report) -> None:
        token = self.keys.alive(self.role)
        if not self._seen_alive:
            r.findings.append(Finding(FAIL, "liveliness", f"token {token} never seen"))
        elif self._lost or not self._alive:
            r.findings.append(Finding(FAIL, "liveliness", (
                f"token {token} lost {self._lost} times"
                + ("" if self._alive else ", not alive at the end"))))
        else:
            r.findings.append(Finding(PASS, "liveliness", f"token {token} alive throughout"))


def watch(bus: Bus, keys: Keys, seconds: float, limits: CheckLimits | None = None, *,
          role: str = ROLE_PLANT, clock: Callable[[], float] = time.monotonic,
          sleep: Callable[[float], None] = time.sleep) -> Report:
    """Watch ``keys``'s device on ``bus`` for ``seconds`` of wall time and judge it."""
    monitor = ConformanceMonitor(keys, limits, role)
    handles = [
        bus.subscribe(keys.sensors, lambda _k, p: monitor.on_sensors(clock(), p)),
        bus.subscribe(keys.plant_status, lambda _k, p: monitor.on_status(clock(), p)),
        bus.subscribe(keys.sensor_burst, lambda _k, p: monitor.on_burst(clock(), p)),
        bus.watch_liveliness(keys.alive(role), lambda _k, a: monitor.on_liveliness(clock(), a)),
    ]
    start = clock()
    try:
        while (left := start + seconds - clock()) > 0:
            sleep(min(left, 0.1))
    finally:
        for h in handles:
            h.close()
    end = clock()
    return monitor.report(end, end - start)
