"""A learning episode as a pure state machine (seed paper Algorithms 1 and 2).

Phases (``hfa_bus.LearningPhase``): EXCITATION -> SOLVING -> APPLIED | REJECTED.

During EXCITATION the exploration signal e(t) is added to the control rate
v = -K0 z + e (the paper's "v = -K0 z + e") and every control step, with its
sub-samples, goes to a ``PanelAccumulator`` (O(interval) memory; see
``learning.panels`` for why whole steps are the quadrature panels). The
learning v is the MEASURED actuator rate of u_p = [delta_ao, delta_ec], which
equals the commanded rate unless a rate limit bites (docs/theory/irl.md section 2).
When the window is full the episode hands the data to a solver; the caller
runs it off the control path and returns the ``LearningResult``.

:class:`AntitheticEpisode` is the noisy-sensor alternative (``IRL_METHOD`` 1,
``learning.antithetic``): two mirrored windows of raw readings for an output-error fit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from autopilot.learning.accumulator import IrlData
from autopilot.learning.antithetic import AntitheticData, AntitheticPlan, AntitheticRecorder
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


@dataclass(frozen=True)
class AntitheticSettings:
    """One output-error run (``learning.antithetic``): the excitation, the windows in
    sensor periods, the start model and the acceptance bar."""

    m: int
    control_step_s: float
    plan: AntitheticPlan
    excitation_rms: float
    band_rad_s: tuple[float, float]
    n_sines: int
    seed: int
    A0: np.ndarray
    B0: np.ndarray
    C: np.ndarray
    max_gap: float

    @property
    def window_s(self) -> float:
        return self.plan.total_steps * self.control_step_s


class AntitheticEpisode:
    """A run of ``+w``, quiet, ``-w`` (``learning.antithetic``) with the same phases as
    :class:`Episode`: EXCITATION over all three periods, then SOLVING, APPLIED | REJECTED.

    The excitation is indexed by sensor period (not by time), so that both windows see
    exactly the mirrored signal. A command computed at period ``k`` is flown over period
    ``k + 1``: the readings of period ``k + 1`` are kept as the response to period ``k``'s
    excitation.
    """

    def __init__(self, s: AntitheticSettings) -> None:
        self.settings = s
        self.step0: int | None = None
        """The period of the first excited command: set by :meth:`begin` once the plant's
        sub-samples flow (a service subscribes to them when a run starts)."""
        self.phase = LearningPhase.EXCITATION
        self.excitation: SumOfSines = sum_of_sines(
            s.m, n_sines=s.n_sines, band_rad_s=s.band_rad_s, rms=s.excitation_rms, seed=s.seed)
        self.recorder: AntitheticRecorder | None = None
        self.derivative_rows: tuple[int, ...] = ()
        self.h_sub_s = s.control_step_s
        self.result = None
        self.reason = ""
        self._last_k = -1

    def begin(self, step: int) -> None:
        """Excite from the command of period ``step`` on (once)."""
        if self.step0 is None:
            self.step0 = step

    def exploration_at(self, step: int) -> np.ndarray:
        """e at period ``step`` (rad/s on the control rate): ``+w``, 0, ``-w``, then 0."""
        if self.phase is not LearningPhase.EXCITATION or self.step0 is None:
            return np.zeros(self.settings.m)
        plan = self.settings.plan
        k = step - self.step0
        where = plan.slot(k)
        if where is None:
            return np.zeros(self.settings.m)
        return plan.sign(k) * self.excitation(where[1] * self.settings.control_step_s)

    @property
    def progress(self) -> float:
        if self.phase is not LearningPhase.EXCITATION:
            return 1.0
        return min(1.0, max(0, self._last_k + 1) / self.settings.plan.total_steps)

    def add_period(self, step: int, y_rows: np.ndarray, u_rows: np.ndarray,
                   h_sub_s: float, derivative_rows: tuple[int, ...]) -> bool:
        """The readings of the period that ended at ``step`` (the response to period
        ``step - 1``); True when the last window is complete."""
        if self.phase is not LearningPhase.EXCITATION or self.step0 is None:
            return False
        k = step - 1 - self.step0
        if self.recorder is None:
            if k < 0:
                return False
            self.recorder = AntitheticRecorder(self.settings.plan, len(y_rows),
                                               y_rows.shape[1], u_rows.shape[1])
            self.derivative_rows = tuple(derivative_rows)
            self.h_sub_s = h_sub_s
        if tuple(derivative_rows) == self.derivative_rows and abs(h_sub_s - self.h_sub_s) \
                <= 1e-9 * self.h_sub_s:
            self.recorder.add(k, y_rows, u_rows)
        self._last_k = max(self._last_k, k)
        if k >= self.settings.plan.total_steps - 1:
            self.phase = LearningPhase.SOLVING
            return True
        return False

    def data(self) -> AntitheticData | None:
        r = self.recorder
        if r is None:
            return None
        s = self.settings
        return AntitheticData(r.y[0], r.u[0], r.y[1], r.u[1], self.derivative_rows,
                              self.h_sub_s, s.A0, s.B0, s.C, s.max_gap, s.seed, r.n_missing)

    finish = Episode.finish
    abort = Episode.abort
