"""Where the law's and the learning's z comes from, behind one call (:meth:`ZSources.step`).

The velocity-form law (seed paper eq. (20)) flies ``v = -K z``. z is, by configuration:

- **measured** (Algorithm 1, full state with derivatives): ``z = [x_c'; e]`` read off the
  sensors, the step's sub-samples from the plant's ``SensorBurst``;
- **state-variable filters** (Algorithm 1, sensors that leave derivatives out, or
  ``IRL_SVF_W`` > 0): every channel through ``learning.state_filters``, z from the filtered
  derivatives;
- **Algorithm 2's filters** (output feedback): ``z_bar = [zeta_u'; zeta_y'; e]`` of the
  rate-driven filters of eq. (33), driven by the actuator rates and V';
- and for the law only, the **hold filter** (``HOLD_EST`` 1, ``autopilot.hold_estimator``):
  a Kalman filter of every sensor whose ``[x'; V_hat - V_ref]`` replaces the measured z once
  it has converged (the learning's data stay the measured ones).

Each step gives :class:`StepZ`: the data's z at the start of the step just ended, at its
sub-samples and at its end (the panels the learning integrates), the input rates over them,
their spacing, and the law's z.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from autopilot.boundary import DESIGN_INPUT_IDX, LEARNER_STATE_IDX, Burst, Measurement
from autopilot.hold_estimator import HoldEstimator
from autopilot.learning.algorithm2 import RateDrivenFilters
from autopilot.learning.quadrature import running_weights
from autopilot.learning.state_filters import StateVariableFilters
from autopilot.settings import A2_ORDER, FILTER_REALIZATION, N_CTRL, N_STATES, ControlSettings

SVF_DEFAULT_RAD_S = 10.0
"""Corner of the state-variable filters when the sensors leave derivatives out."""
U_P = slice(DESIGN_INPUT_IDX[0], DESIGN_INPUT_IDX[-1] + 1)
"""u_p = [delta_ao, delta_ec] as a slice of the 5 inputs (contiguous: no copy to index)."""
assert tuple(range(5))[U_P] == DESIGN_INPUT_IDX
_X_C = np.array(LEARNER_STATE_IDX)
"""The learner's states x_c (with h) among the plant's."""


@dataclass(slots=True)
class LastStep:
    """What the previous control step left for this one."""

    step: int
    z_end: np.ndarray
    """The data's z at the previous step's end (this step's first panel sample)."""
    exploring: bool
    """Whether the excitation ran in the previous step."""
    u_p: np.ndarray
    """The measured u_p at the previous step's end (where this step's ramp starts)."""


@dataclass(slots=True)
class StepZ:
    """One step's z (see the module docstring). Made once per control step: slots, not
    frozen (a frozen dataclass's ``__init__`` costs about 1 us more, per step)."""

    Z: np.ndarray
    """The data's z at the step's start, its sub-samples and its end ((n + 1) x n_z)."""
    V: np.ndarray
    """The input rate: the step's measured one (2,), or per sample ((n + 1) x 2)."""
    h_sub: float
    """Spacing of the rows of ``Z`` (s)."""
    z: np.ndarray
    """The law's z (n_z,)."""


class ZSources:
    """The configured z source for one core (``docs/learning/adding-a-method.md``)."""

    def __init__(self, s: ControlSettings, events: list[str] | None = None) -> None:
        self.s = s
        self.filters = (RateDrivenFilters(A2_ORDER, N_CTRL, 1, s.observer_pole,
                                          FILTER_REALIZATION) if s.algorithm == 2 else None)
        self.missing_derivatives = False
        """The last measurement left derivatives out (the state-variable filters run)."""
        self.events: list[str] = [] if events is None else events
        """Where what the hold filter does is said (the core's event list)."""
        self.hold_took_over = False
        """The hold filter took the law over at the last step (the steady window restarts)."""
        self._v_data_ft_s = math.nan
        """Algorithm 2's data airspeed: the integral of V' over the excitation."""
        self._v_rate_last = 0.0
        self._svf: StateVariableFilters | None = None
        self._svf_prev: np.ndarray | None = None
        self._svf_h = 0.01
        self._hold_est: HoldEstimator | None = None
        self._hold_in_charge = False

    @property
    def uses_filters(self) -> bool:
        """Whether the steps need every sub-sample (the plant's ``SensorBurst``) all the time:
        Algorithm 2's filters and the state-variable filters are stepped through them."""
        return self.filters is not None or self.s.svf_rad_s > 0 or self.missing_derivatives

    def engage(self, m: Measurement) -> None:
        """Restart every filter at rest at this sample (bumpless engagement)."""
        self._svf = None
        if self._hold_est is not None:
            self._hold_est.reset()
        if self.filters is not None:
            # The filters run on the rates and start at rest (w = zeta' = 0): the
            # parameterization x_p = M_u zeta_u + M_y zeta_y (Lemma 2) holds for deviations
            # from the trim, and filters at rest on absolute values would start with an
            # error that decays only like (5t)^5 e^(-5t) (docs/theory/irl.md section 3).
            self.filters.reset()
            self._v_data_ft_s = float(m.x[0])
            self._v_rate_last = float(m.x_dot[0])

    def step(self, m: Measurement, burst: Burst | None, reference_ft_s: float, h: float,
             last: LastStep | None, exciting: bool) -> StepZ:
        """This step's z (``exciting``: an excitation runs, Algorithm 2's data airspeed
        integrates V' instead of reading V)."""
        e = m.x[0] - reference_ft_s
        self.missing_derivatives = bool(m.missing_derivatives)
        ok = burst is not None and burst.matches(m)
        if self.s.algorithm == 1 and (self.s.svf_rad_s > 0 or self.missing_derivatives):
            Z, V = self._svf_samples(m, burst if ok else None, reference_ft_s, h)
            h_sub = self._svf_h
        elif self.filters is None:
            Z = self._measured(m, burst if ok else None, reference_ft_s, e, last)
            V = m.u_rate[U_P]
            h_sub = burst.h_sub_s if ok and len(Z) > 2 else h
        else:
            Z = self._algorithm2(m, burst if ok else None, reference_ft_s, h, last, exciting)
            V = m.u_rate[U_P]
            h_sub = burst.h_sub_s if ok and len(Z) > 2 else h
        z = Z[-1]
        if self.filters is not None:  # the law uses the measured error
            z = z.copy()
            z[-1] = e
        return StepZ(Z, V, h_sub, self._law_z(m, h, z, reference_ft_s))

    # -- measured ------------------------------------------------------------------------
    @staticmethod
    def _measured(m: Measurement, burst: Burst | None, v_cmd: float, e: float,
                  last: LastStep | None) -> np.ndarray:
        n = len(burst.airspeed_ft_s) if burst is not None else 1
        Z = np.empty((n + 1, N_STATES + 1))
        if burst is not None:
            Z[1:, :N_STATES] = burst.x_dot[:, _X_C]
            Z[1:, N_STATES] = burst.airspeed_ft_s - v_cmd
        else:
            Z[1, :N_STATES] = m.x_dot[_X_C]
            Z[1, N_STATES] = e
        Z[0] = last.z_end if last is not None else Z[1]
        return Z

    # -- Algorithm 2's rate-driven filters ------------------------------------------------
    def _algorithm2(self, m: Measurement, burst: Burst | None, v_cmd: float, h: float,
                    last: LastStep | None, exciting: bool) -> np.ndarray:
        """z_bar at the start of the step just ended, its sub-samples, and now.

        Advances the rate-driven filters through the sub-samples (the actuator rate is
        constant over the step: the plant ramps each command) and builds the data's error
        from the integral of V' across them (fourth-order running weights), anchored to the
        measured V whenever no excitation is running. Within an excitation the data's V then
        agrees with the rates the filters see to quadrature accuracy, where the measured V
        carries rounding of its own (V = 68 ft/s against deviations of 1e-7).
        """
        u_end = m.u[U_P]
        u_start = last.u_p if last is not None else u_end
        u_rate = (u_end - u_start) / h
        if burst is not None:
            v_rates = np.concatenate([[self._v_rate_last], burst.x_dot[:, 0]])
            h_sub = burst.h_sub_s
        else:
            v_rates = np.array([self._v_rate_last, m.x_dot[0]])
            h_sub = h
        n = len(v_rates) - 1
        v_sub = self._v_data_ft_s + h_sub * (_running_weights(n) @ v_rates)
        if not np.all(np.isfinite(v_sub)):
            v_sub = np.full(n, float(m.x[0]))
        f = self.filters
        f.start_step(u_rate)
        Z = np.empty((n + 1, f.n_z_bar))
        for j in range(n):
            f.step(u_rate, v_rates[j + 1], h_sub)
            Z[j + 1, :-1] = f.W.ravel()
        Z[1:, -1] = v_sub - v_cmd
        Z[0] = last.z_end if last is not None else Z[1]
        self._v_data_ft_s = float(v_sub[-1]) if exciting else float(m.x[0])
        self._v_rate_last = float(v_rates[-1])
        return Z

    # -- state-variable filters (learning/state_filters.py) --------------------------------
    def _svf_samples(self, m: Measurement, burst: Burst | None, v_ref: float, h: float):
        """``(Z, V)``: the filtered z and v at the start of the step just ended, its
        sub-samples and its end (the filters are stepped through the sub-samples: burst
        values where the burst has them, the two Sensors samples interpolated otherwise).

        Channels: the 7 states, the 7 derivatives (0 where not measured), e, v (2). z takes
        a measured derivative filtered, or else the derivative of the filtered state;
        theta' is the filtered q and eta' the filtered eta_dot (the kinematics).
        """
        lam = self.s.svf_rad_s if self.s.svf_rad_s > 0 else SVF_DEFAULT_RAD_S
        xd = np.where(np.isfinite(m.x_dot), m.x_dot, 0.0)
        v = m.u_rate[U_P]
        now = np.concatenate([m.x, xd, [m.x[0] - v_ref], v])
        f = self._svf
        if f is None or f.lam != lam or not f.started or self._svf_prev is None:
            f = self._svf = StateVariableFilters(len(now), lam)
            f.reset(np.concatenate([m.x, xd, [now[14]], np.zeros(2)]))
            self._svf_prev = now
            self._svf_h = h
            z = self._svf_z(m)
            return np.vstack([z, z]), np.zeros((2, 2))
        n = len(burst.airspeed_ft_s) if burst is not None else 1
        h_sub = burst.h_sub_s if burst is not None else h
        prev = self._svf_prev
        Z = np.empty((n + 1, N_STATES + 1))
        V = np.empty((n + 1, N_CTRL))
        Z[0] = self._svf_z(m)
        V[0] = f.value[15:17]
        f.hold_from(slice(15, 17), v)  # the rate jumps at the step: constant over it
        for j in range(n):
            frac = (j + 1) / n
            s_j = prev + frac * (now - prev)
            s_j[15:17] = v  # the rate is constant over the step (the plant ramps commands)
            if burst is not None:
                s_j[0] = burst.airspeed_ft_s[j]
                bxd = burst.x_dot[j]
                s_j[7:14] = np.where(np.isfinite(bxd), bxd, 0.0)
                s_j[14] = burst.airspeed_ft_s[j] - v_ref
            f.step(s_j, h_sub)
            Z[j + 1] = self._svf_z(m)
            V[j + 1] = f.value[15:17]
        self._svf_prev = now
        self._svf_h = h_sub
        return Z, V

    def _svf_z(self, m: Measurement) -> np.ndarray:
        f = self._svf
        val, der = f.value, f.derivative
        miss = m.missing_derivatives
        z = np.empty(N_STATES + 1)
        for k, i in enumerate((0, 1, 2)):  # V', alpha', h': measured, else differentiated
            z[k] = der[i] if miss >> i & 1 else val[7 + i]
        # theta' = q and eta' = eta_dot: read from the derivative channels, which the burst
        # carries at every sub-sample (the gyros; the states only come with Sensors)
        q_ch = 4 if miss >> 3 & 1 else 10
        r_ch = 6 if miss >> 5 & 1 else 12
        z[3] = val[q_ch]
        z[4] = der[q_ch] if miss >> 4 & 1 else val[11]
        z[5] = val[r_ch]
        z[6] = der[r_ch] if miss >> 6 & 1 else val[13]
        z[7] = val[14]
        return z

    # -- noisy sensors: the hold's Kalman filter (hold_estimator.py) -----------------------
    def hold_filter_wanted(self) -> bool:
        return bool(self.s.hold_estimator and self.s.algorithm == 1 and self.s.oe_model)

    def hold_filter_starting(self) -> bool:
        """The hold filter is wanted and has not yet taken over nor failed (the law changes
        when it does, so nothing is steady before)."""
        est = self._hold_est
        return self.hold_filter_wanted() and (est is None or est.failure is None) and not (
            est is not None and est.running)

    def _law_z(self, m: Measurement, h: float, z: np.ndarray, v_ref: float) -> np.ndarray:
        """The law's z: the filter's ``[x'; V_hat - V_ref]`` when the hold filter is wanted
        and runs; else the data's z."""
        self.hold_took_over = False
        if not self.hold_filter_wanted():
            self._hold_est = None
            return z
        est = self._hold_est
        if est is None or est.q_scale != self.s.hold_estimator_q:
            A, B, _ = self.s.oe_model
            est = self._hold_est = HoldEstimator(A, B, self.s.hold_estimator_q)
        failure = est.failure
        w = est.update(m.x, m.x_dot, m.u_rate[U_P], m.missing_derivatives, h)
        if est.failure is not None and failure is None:
            self.events.append(f"hold filter not used: {est.failure}")
        if w is None:  # starting, failed or restarted (a skipped sample keeps it in charge)
            self._hold_in_charge = self._hold_in_charge and est.running
            return z
        if not self._hold_in_charge:
            self._hold_in_charge = self.hold_took_over = True
            self.events.append(f"hold filter in charge: {est.noise_summary()}")
        return np.concatenate([w, [est.airspeed_ft_s - v_ref]])

    @property
    def state_filters_running(self) -> bool:
        """The state-variable filters make z (their data are centered before a solve)."""
        return self._svf is not None

    @property
    def hold_estimator(self) -> HoldEstimator | None:
        """The hold filter (None when not wanted)."""
        return self._hold_est


@functools.lru_cache(maxsize=8)
def _running_weights(n: int) -> np.ndarray:
    return running_weights(n)
