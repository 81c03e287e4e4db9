"""The two judgements that guard a learning run: may it start (steady), must it stop (excursion).

Both are pure, fed one control step at a time by the core, and each is one object:

- :class:`SteadyGuard`: steady for learning means the mean of every monitored signal over the
  steady window within ``steady_ratio`` times the rms the run's excitation will cause in it
  (``autopilot.steadiness`` judges the window), and |e|, |V'| within absolute limits. The rms
  per unit excitation starts at figures measured at 5 deg and is learned from each accepted
  episode's own data (model-free).
- :class:`ExcursionStop`: an excitation that takes V or the dihedral further than the limits
  from where it began is stopped, judged on low-passed readings with a margin for their noise.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.boundary import DESIGN_INPUT_IDX, Measurement
from autopilot.settings import ControlSettings
from autopilot.steadiness import SteadinessMonitor, SteadySignal
from hfa_bus.units import FT_TO_M

MONITORED = {
    # (name, unit, rms per unit excitation rms): measured with the factory gain at 0, 5
    # and 10 deg (two seeds each, the default band); the last two are V' and e.
    1: (("alpha'", "rad/s", 0.25), ("climb rate", "ft/s", 8.0), ("theta'", "rad/s", 0.35),
        ("q'", "rad/s^2", 3.0), ("dihedral rate", "rad/s", 0.2), ("eta_dot'", "rad/s^2", 0.45),
        ("V'", "ft/s^2", 4.0), ("|e|", "ft/s", 4.0)),
    # Algorithm 2 sees no h' and no dihedral: a slow transient shows in the surface rates.
    2: (("delta_ao'", "rad/s", 1.0), ("delta_ec'", "rad/s", 1.0), ("V'", "ft/s^2", 4.0),
        ("|e|", "ft/s", 4.0)),
}
"""What the steadiness check watches: all of z (Algorithm 1); the surface rates, V' and e
(Algorithm 2)."""
_MONITORED_Z = np.array([1, 2, 3, 4, 5, 6, 0, 7])
"""z entries in ``MONITORED[1]`` order (V' and e last, for the absolute limits)."""

EXCURSION_LOWPASS_S = 0.25
"""Time constant of the low-pass through which the excursion stop sees V and the dihedral."""
EXCURSION_NOISE_S = 5.0
"""Time constant over which the excursion stop estimates the readings' noise variance."""
EXCURSION_NOISE_SIGMAS = 3.0
"""The stop's limits are lowered by this many sigma of the low-passed readings' noise: on
``typical`` (2 mrad) 0.07 deg of the dihedral's 0.5, so the aircraft, not the reading,
stays within 0.5 (a stop at the reading's 0.50 let the truth reach 0.505)."""


class SteadyGuard:
    """Whether the flight is steady enough for a learning run (see the module docstring)."""

    def __init__(self, s: ControlSettings) -> None:
        self.s = s
        self.algorithm = s.algorithm
        monitored = MONITORED[s.algorithm]
        self.monitor = SteadinessMonitor(
            tuple(SteadySignal(name, math.inf, unit) for name, unit, _ in monitored),
            s.steady_time_s, blocks=s.steady_blocks)
        self.response_per_rms = np.array([r for *_, r in monitored], float)
        """Expected rms of each monitored signal per unit excitation rms."""
        self._exc_sq = np.zeros(len(monitored))
        self._exc_n = 0

    def signals(self, m: Measurement, z: np.ndarray, e: float) -> np.ndarray:
        """The monitored signals of this step (``MONITORED`` order)."""
        if self.algorithm == 1:
            return z[_MONITORED_Z]
        return np.array((m.u_rate[DESIGN_INPUT_IDX[0]], m.u_rate[DESIGN_INPUT_IDX[1]],
                         m.x_dot[0], e))

    def add(self, values: np.ndarray, h: float, exploring: bool) -> None:
        """One step's signals into the window (and into the episode's rms while exciting)."""
        self.monitor.add(values, h)
        if exploring:
            self._exc_sq += values * values
            self._exc_n += 1

    def reset(self) -> None:
        """Restart the window: what was steady before proves nothing now."""
        self.monitor.reset()

    def episode_started(self) -> None:
        self._exc_sq = np.zeros_like(self._exc_sq)
        self._exc_n = 0

    def learn_response(self, rms_exc: float) -> None:
        """Keep the rms each monitored signal had during the episode just finished, per
        unit excitation rms (the next steadiness limits; model-free)."""
        n = self._exc_n
        if n == 0 or not rms_exc > 0:
            return
        rms = np.sqrt(self._exc_sq / n) / rms_exc
        if np.all(np.isfinite(rms)) and np.all(rms > 0):
            self.response_per_rms = rms

    def verdict(self, s: ControlSettings) -> tuple[bool, str]:
        """Steady now, and if not why (``SteadinessMonitor.verdict``)."""
        limits = s.steady_ratio * s.run_excitation_rms * self.response_per_rms
        limits[-2] = min(limits[-2], s.steady_rate_ft_s2)  # V' (absolute: flying well)
        limits[-1] = min(limits[-1], s.steady_error_ft_s)  # e
        self.monitor.limits = limits
        return self.monitor.verdict()


class ExcursionStop:
    """Stops an excitation that moved V or the dihedral too far from where it began.

    V and the dihedral pass a first-order low-pass (``EXCURSION_LOWPASS_S``) every step, so
    the stop judges the aircraft, not a noisy sample: on the ``typical`` sensors single
    samples of the pitot (0.1 m/s rms) moved 0.54 m/s from the start while the airspeed
    moved 0.01 m/s, and stopped the run. The filter leaves sqrt(h / (2 tau)) = 0.14 of the
    noise (0.014 m/s, 0.3 mrad). The readings' noise is estimated here too, in the hold only
    (what the excitation moves is not noise), for the stop's margin (:meth:`margin`).
    """

    def __init__(self) -> None:
        self.restart()
        self._noise_var = (0.0, 0.0)

    def restart(self) -> None:
        """The low-pass restarts from the next sample (engagement)."""
        self._lowpass: tuple[float, float] | None = None
        self._origin: tuple[float, float] | None = None

    def episode_started(self) -> None:
        """The next step's low-passed readings are the excitation's origin."""
        self._origin = None

    def observe(self, m: Measurement, h: float, exploring: bool) -> tuple[float, float]:
        """One step's V and dihedral into the low-pass (and noise estimate); the low-passed
        pair."""
        x = (float(m.x[0]), float(m.x[5]) if m.full_state else math.nan)
        lp = self._lowpass
        if lp is None:
            self._lowpass = x
            self._noise_var = (0.0, 0.0)
            return x
        a = min(1.0, h / EXCURSION_LOWPASS_S)
        b = 0.0 if exploring else min(1.0, h / EXCURSION_NOISE_S)
        # what the low-pass takes out of a reading is (nearly all) the reading's noise
        self._noise_var = tuple(
            vi + b * ((xi - li) ** 2 - vi) if math.isfinite(xi - li) else vi
            for xi, li, vi in zip(x, lp, self._noise_var, strict=True))
        # a channel that was not finite (no dihedral in output-only flight) restarts
        self._lowpass = tuple(
            li + a * (xi - li) if math.isfinite(li) else xi for xi, li in zip(x, lp, strict=True))
        return self._lowpass

    def margin(self, k: int, h: float) -> float:
        """What the low-pass's noise may add to a move from the origin, channel ``k``:
        ``EXCURSION_NOISE_SIGMAS`` sigma of the difference of two low-passed readings,
        ``sigma sqrt(2 a / (2 - a))`` for white noise of std sigma (``a = h / tau``)."""
        a = min(1.0, h / EXCURSION_LOWPASS_S)
        return EXCURSION_NOISE_SIGMAS * math.sqrt(self._noise_var[k] * 2.0 * a / (2.0 - a))

    def check(self, s: ControlSettings, smooth: tuple[float, float], full_state: bool,
              h: float) -> str | None:
        """None while within the limits, else what moved (the reason to stop)."""
        if self._origin is None:
            self._origin = smooth
            return None
        v0, eta0 = self._origin
        dv = abs(smooth[0] - v0)
        deta = abs(smooth[1] - eta0) if full_state else 0.0
        # judged with the noise's margin, so that the aircraft stays within the limits
        v_limit = max(0.0, s.excursion_airspeed_ft_s - self.margin(0, h))
        eta_limit = max(0.0, s.excursion_eta_rad - self.margin(1, h))
        if dv <= v_limit and not deta > eta_limit:
            return None
        if dv > v_limit:
            return (f"airspeed moved {dv * FT_TO_M:.2f} m/s (limit {v_limit * FT_TO_M:.2f} "
                    "on these sensors)")
        return (f"dihedral moved {math.degrees(deta):.2f} deg (limit "
                f"{math.degrees(eta_limit):.2f} on these sensors)")
