"""A learning episode as a pure state machine (seed paper Algorithms 1 and 2).

Phases (``hfa_bus.LearningPhase``): EXCITATION -> SOLVING -> APPLIED | REJECTED.

During EXCITATION the exploration signal e(t) is added to the control rate
v = -K0 z + e (the paper's "v = -K0 z + e") and every control step, with its
sub-samples, goes to a ``PanelAccumulator`` (O(interval) memory; see
``learning.panels`` for why whole steps are the quadrature panels). The
learning v is the MEASURED actuator rate of u_p = [delta_ao, delta_ec], which
equals the commanded rate unless a rate limit bites (irl-notes section 2).
When the window is full the episode hands the data to a solver; the caller
runs it off the control path and returns the ``LearningResult``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from autopilot.learning.accumulator import IrlData
from autopilot.learning.excitation import SumOfSines, sum_of_sines
from autopilot.learning.panels import PanelAccumulator
from hfa_bus import LearningPhase


@dataclass(frozen=True)
class EpisodeSettings:
    """Window and excitation of one episode."""

    algorithm: int
    n_z: int
    m: int
    control_step_s: float
    steps_per_interval: int
    n_intervals: int
    excitation_rms: float
    band_rad_s: tuple[float, float]
    n_sines: int
    seed: int

    @property
    def window_s(self) -> float:
        return self.n_intervals * self.steps_per_interval * self.control_step_s


class Episode:
    """One learning episode; feed it control samples, take the data when ready."""

    def __init__(self, s: EpisodeSettings, t0_s: float) -> None:
        self.settings = s
        self.t0_s = t0_s
        self.phase = LearningPhase.EXCITATION
        self.excitation: SumOfSines = sum_of_sines(
            s.m, n_sines=s.n_sines, band_rad_s=s.band_rad_s, rms=s.excitation_rms, seed=s.seed)
        self.acc = PanelAccumulator(s.n_z, s.m, s.steps_per_interval, s.n_intervals)
        self.result = None
        self.reason = ""

    def exploration(self, t_s: float) -> np.ndarray:
        """e(t) (rad/s on the control rate) while exciting, else zeros."""
        if self.phase is not LearningPhase.EXCITATION:
            return np.zeros(self.settings.m)
        return self.excitation(t_s - self.t0_s)

    @property
    def progress(self) -> float:
        """0..1 through the data window (1 once solving)."""
        if self.phase is not LearningPhase.EXCITATION:
            return 1.0
        return min(1.0, self.acc.n_intervals / self.settings.n_intervals)

    def add_step(self, step: int, Z, v_measured, h_sub: float) -> bool:
        """Accumulate one control step (samples ``Z`` start..end); True when the window filled."""
        if self.phase is not LearningPhase.EXCITATION:
            return False
        self.acc.add_step(step, Z, v_measured, h_sub)
        if self.acc.full:
            self.phase = LearningPhase.SOLVING
            return True
        return False

    def data(self) -> IrlData:
        return self.acc.data()

    def finish(self, result) -> None:
        """Record the solver's result (applied by the caller only if accepted)."""
        self.result = result
        if result.accepted:
            self.phase = LearningPhase.APPLIED
        else:
            self.phase = LearningPhase.REJECTED
            self.reason = result.reason or "rejected"

    def abort(self, reason: str) -> None:
        self.phase = LearningPhase.REJECTED
        self.reason = reason
