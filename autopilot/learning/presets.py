"""Named learning settings: good defaults, and the seed paper's settings for comparison.

``ALGORITHM1`` / ``ALGORITHM2`` are the defaults (docs/theory/irl.md sections 2-3): 1 ms samples,
composite Boole quadrature, independent 50-sine excitation per input in 0.2-50 rad/s (highest
frequency x sample step = 0.05) of 1e-6 rad/s rms per channel, Algorithm 1 over N = 200
intervals of 52 ms (10.4 s), Algorithm 2 over N = 400 intervals of 52 ms (20.8 s: long enough
for the phugoid) after discarding 7.5 s of the parameterization transient, with the scaled
companion filter realization.

Why these numbers (measured on the nonlinear VFA at eta = 5 deg, 10 seeds, see the tests):
the learning error is the plant's nonlinearity seen through the conditioning of the data, so
it grows with the excitation (gain error about proportional to the rms) until floating-point
resolution of the deviations takes over below about 1e-7 rad/s; a 10 s window instead of 4 s
cuts the worst-case data condition number from about 1.5e5 to 5e3. Algorithm 2's data are far
worse conditioned (cond 3e8 - 2.5e10 for its 228 columns), so on the nonlinear plant its
excitation must be smaller still (1e-8 rad/s rms). These amplitudes only make sense in an exact
simulation: with real sensor noise the noise floor, not the nonlinearity, sets the error (the
notes: standard rows fail at 1e-5 relative noise).

``PAPER_ALGORITHM1`` / ``PAPER_ALGORITHM2`` reproduce the paper (Section IV, Table 2, eq. (38)):
N = 200, dT = 0.01 s; N = 400, dT = 0.02 s from t = 0 with cold filters; excitation
``1000 sum_{200} sin(w_i t)``, ``w_i ~ U[-200, 200]``; ``K0 = 0``. They are unreliable (notes:
Algorithm 1 median gain error 1.2e-2 on the VFA, Algorithm 2 fails) and ``K0 = 0`` is rejected
by the checks; they exist to document that.

Cost weights are not recoverable from our copy of the paper (Table 2 is missing), so
:func:`default_weights` defines the project's: ``Q = I`` on ``z = [x_p'; e]``, ``R = 10 I``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .accumulator import IntervalAccumulator
from .excitation import SumOfSines, paper_eq38, sum_of_sines
from .quadrature import steps_multiple


@dataclass(frozen=True)
class LearningSettings:
    """One learning protocol. Times in seconds, frequencies in rad/s.

    ``excitation_rms`` is per input channel, in the units of ``v`` (actuator rate, rad/s).
    ``discard_s`` is how long after the start of an episode samples are ignored (Algorithm 2's
    parameterization transient). ``initial_gain`` is ``"configured"`` (a stabilizing gain from
    configuration or the last learned one) or ``"zero"`` (the paper's Remark 11, rejected).
    """

    name: str
    n_intervals: int
    samples_per_interval: int
    sample_step_s: float
    quadrature: str = "boole"
    excitation_kind: str = "multisine"  # or "paper_eq38"
    n_sines: int = 50
    band_rad_s: tuple[float, float] = (0.2, 50.0)
    excitation_rms: float = 1e-6
    discard_s: float = 0.0
    tol: float = 1e-10
    max_iter: int = 30
    observer_pole_rad_s: float = -5.0
    realization: str = "scaled_companion"
    filters_start_steady: bool = True
    initial_gain: str = "configured"

    def __post_init__(self) -> None:
        if self.samples_per_interval % steps_multiple(self.quadrature):
            raise ValueError(f"{self.name}: {self.samples_per_interval} steps per interval do "
                             f"not fit the {self.quadrature} rule")
        if self.n_intervals < 1 or not self.sample_step_s > 0:
            raise ValueError(f"{self.name}: need N >= 1 and a positive sample step")

    @property
    def interval_s(self) -> float:
        """``dT``."""
        return self.samples_per_interval * self.sample_step_s

    @property
    def window_s(self) -> float:
        """Length of the data window, ``N dT`` (after ``discard_s``)."""
        return self.n_intervals * self.interval_s

    @property
    def episode_s(self) -> float:
        """Excitation time needed: ``discard_s + N dT``."""
        return self.discard_s + self.window_s

    def excitation(self, n_channels: int, seed: int) -> SumOfSines:
        """The exploration signal of this protocol, seeded."""
        if self.excitation_kind == "paper_eq38":
            return paper_eq38(n_channels, seed=seed)
        return sum_of_sines(n_channels, n_sines=self.n_sines, band_rad_s=self.band_rad_s,
                            rms=self.excitation_rms, seed=seed)

    def accumulator(self, n_z: int, m: int, episode_start_s: float = 0.0) -> IntervalAccumulator:
        """An empty accumulator for this protocol, for an episode starting at the given time."""
        return IntervalAccumulator(n_z, m, self.samples_per_interval, self.sample_step_s,
                                   rule=self.quadrature,
                                   start_time_s=episode_start_s + self.discard_s,
                                   max_intervals=self.n_intervals)


ALGORITHM1 = LearningSettings(name="algorithm1", n_intervals=200, samples_per_interval=52,
                              sample_step_s=1e-3)
ALGORITHM2 = LearningSettings(name="algorithm2", n_intervals=400, samples_per_interval=52,
                              sample_step_s=1e-3, discard_s=7.5, max_iter=40,
                              excitation_rms=1e-8)
PAPER_ALGORITHM1 = LearningSettings(
    name="paper_algorithm1", n_intervals=200, samples_per_interval=8, sample_step_s=1.25e-3,
    excitation_kind="paper_eq38", excitation_rms=float("nan"), initial_gain="zero")
PAPER_ALGORITHM2 = LearningSettings(
    name="paper_algorithm2", n_intervals=400, samples_per_interval=16, sample_step_s=1.25e-3,
    excitation_kind="paper_eq38", excitation_rms=float("nan"), realization="companion",
    filters_start_steady=False, initial_gain="zero")

# A plant stepped by a 1 kHz command stream with a straight ramp per step (plant_sim's
# command_ramp_s): the actuator rate is piecewise constant, so z' jumps at every sample and the
# quadrature drops to second order; a lower band keeps (omega h)^2 small. Log v at each sample
# as the mean of the actuator rates of the steps before and after it.
SITL_ALGORITHM1 = dataclasses.replace(ALGORITHM1, name="sitl_algorithm1", band_rad_s=(0.2, 20.0))

PRESETS = {s.name: s for s in (ALGORITHM1, ALGORITHM2, SITL_ALGORITHM1, PAPER_ALGORITHM1,
                               PAPER_ALGORITHM2)}


def default_weights(n_z: int = 7, m: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """The library's reference ``(Q, R)`` for ``J = int z^T Q z + v^T R v``: ``Q = I``,
    ``R = 10 I`` (its tests and presets). The autopilot flies ``R = 100 I`` by default (its
    ``LQR_*`` parameters, ``autopilot.parameters``, say why).

    On the VFA at eta = 5 deg the LQR-PI closed loop then has its slowest poles at -0.031,
    -1.0 and -3.3 +/- 3.2j rad/s and its fastest at -17.6 +/- 13.7j rad/s.
    """
    return np.eye(n_z), 10.0 * np.eye(m)
