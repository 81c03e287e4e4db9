"""Is the aircraft steady enough to learn? (pure: samples in, verdict and reason out).

A learning episode adds a tiny excitation (default 1e-7 rad/s rms on the surface rates,
responses of 1e-8..1e-6 in z) to whatever the aircraft is doing. Ambient motion in z that
is large against it dominates the data: after an in-flight trim move the slow modes
(closed-loop time constant about 50 s) leave a climb rate of 1e-3 ft/s and a dihedral
rate of 1e-4 rad/s that decay for minutes, and along that path the Jacobian changes. On
the nonlinear VFA a run started 60 s after a 5 -> 8 deg move was rejected ("the data show
K0 is not stabilizing") although the gain in use was stabilizing; started after 200 s
(climb rate 8e-5 ft/s rms) it learned to a cost gap of 3.6e-6, after 400 s to 1.6e-8.

Hence the limits are RELATIVE to the excitation (``AutopilotCore`` sets them to
``steady_ratio`` times the response the next episode's excitation will cause), and each
monitored signal must have a small MEAN over the last ``window_s``: the mean, not the
samples, so that sensor noise does not keep a steady aircraft from learning. A mean
counts as zero when it is within its limit or within three standard errors of itself.

The standard error is that of CORRELATED samples (batch means): each block is cut into
``SUB_BLOCKS`` equal stretches, and ``SE = s / sqrt(SUB_BLOCKS)`` with ``s`` the spread of
the stretches' means about their block's mean, pooled over the blocks. The naive
``sigma / sqrt(N)`` holds for white samples only; what the autopilot monitors is filtered
(the state-variable filters) and moved by the noise through the feedback, and on the
``typical`` sensors (and 1/100 of them) the spread of 2 s means was 2.5-5 times the naive
figure, so that a steady aircraft was never steady (measured: 0 % of 60 s). Stretches of
0.4 s follow the measured spread within a factor 0.8-2 on every signal
(``docs/learning/noisy-sensors.md``). A smooth transient has stretches of nearly equal means,
hence a small
error, and is still caught.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SUB_BLOCKS = 5
"""Stretches per block for the standard error of its mean (2 s blocks: 0.4 s each)."""


@dataclass(frozen=True)
class SteadySignal:
    """One monitored signal: its name in reasons, the largest steady mean, and unit."""

    name: str
    limit: float
    unit: str


class SteadinessMonitor:
    """Ring buffer of the last ``window_s`` of samples of ``signals`` (one row per step)."""

    def __init__(self, signals: tuple[SteadySignal, ...], window_s: float,
                 step_s: float = 0.01, blocks: int = 1) -> None:
        if not (math.isfinite(window_s) and window_s > 0):
            raise ValueError(f"steady window must be positive, got {window_s}")
        self.signals = signals
        self.window_s = window_s
        self.blocks = int(blocks)
        """The window is split into this many blocks, and each block's mean must be small:
        a slow oscillating transient passes a single mean near its turning point."""
        self.limits = np.array([s.limit for s in signals], float)
        """The largest steady mean of each signal (may be changed between verdicts)."""
        self._resize(step_s)

    def _resize(self, step_s: float) -> None:
        self.step_s = step_s
        self._n = max(2, round(self.window_s / step_s))
        self._buf = np.zeros((self._n, len(self.signals)))
        self.reset()

    def reset(self) -> None:
        """Forget the samples (a setpoint change, a re-engagement)."""
        self._count = 0
        self._i = 0

    def add(self, values, step_s: float | None = None) -> None:
        """One sample per control step; a non-finite sample restarts the window."""
        if step_s is not None and abs(step_s - self.step_s) > 1e-9 * self.step_s:
            self._resize(step_s)
        row = self._buf[self._i]
        row[:] = values
        if not np.isfinite(row).all():
            self.reset()
            return
        self._i = (self._i + 1) % self._n
        self._count = min(self._count + 1, self._n)

    def verdict(self) -> tuple[bool, str]:
        """``(steady, reason)``; the reason names the first signal that is not steady."""
        if self._count < self._n:
            held = math.floor(10.0 * self._count * self.step_s) / 10.0
            return False, f"steady {held:.1f} of {self.window_s:.0f} s"
        # oldest sample first, so that the blocks are consecutive stretches of time
        ordered = np.roll(self._buf, -self._i, axis=0)
        block_s = self.window_s / self.blocks
        parts = np.array_split(ordered, self.blocks)
        allowed = np.maximum(self.limits, 3.0 * _standard_error(parts))
        for part in parts:
            mean = part.mean(axis=0)
            for k, sig in enumerate(self.signals):
                if abs(mean[k]) > allowed[k]:
                    return False, (f"{sig.name} {mean[k]:.2g} {sig.unit} (mean over "
                                   f"{block_s:.0f} s; steady below {allowed[k]:.2g})")
        return True, ""


def _standard_error(parts: list[np.ndarray]) -> np.ndarray:
    """Standard error of one block's mean per signal, from batch means pooled over blocks.

    Each block (rows: samples) is cut into ``SUB_BLOCKS`` stretches; the stretches' means
    scatter about their block's mean with variance ``s^2`` (pooled, ``blocks (SUB_BLOCKS -
    1)`` degrees of freedom), and a block's mean has variance ``s^2 / SUB_BLOCKS`` as long
    as the samples' correlation is shorter than a stretch. Blocks too short to cut fall
    back on the white-sample figure ``std / sqrt(N)``.
    """
    dev, dof = 0.0, 0
    for part in parts:
        n = len(part) // SUB_BLOCKS
        if n < 2:
            continue
        means = part[: n * SUB_BLOCKS].reshape(SUB_BLOCKS, n, -1).mean(axis=1)
        dev = dev + ((means - means.mean(axis=0)) ** 2).sum(axis=0)
        dof += SUB_BLOCKS - 1
    if dof == 0:
        return np.max([p.std(axis=0, ddof=1) / math.sqrt(len(p)) for p in parts], axis=0)
    return np.sqrt(dev / dof / SUB_BLOCKS)
