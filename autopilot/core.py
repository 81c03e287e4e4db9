"""The autopilot's control and learning logic (pure: measurements in, commands out).

Control law (seed paper eq. (20) in velocity form, irl-notes section 1): with
e = V - V_cmd and

    full state (Algorithm 1):  z = [x_c'; e]                  (8 entries)
    output only (Algorithm 2): z_bar = [zeta_u'; zeta_y'; e]  (22 entries, eq. (33))

with x_c = [V, alpha, h, theta, q, eta, eta_dot]: the paper's x_p with the altitude
kept (its z entry is the climb rate h' = V sin(gamma)). Without it z' = A z + B v is
not closed (V' and alpha' depend on h through the air density) and repeated learning
drifts (``learning/README.md``, "Why the learner keeps the altitude").

the control rate is v = -K z (+ exploration e(t) while learning) and the
command u_p = [delta_ao, delta_ec] integrates it, u_p(k) = u_p(k-1) + v h.
That needs no trim values, starts bumplessly from the measured actuator
positions, and cannot wind up: the integrated quantity is the command itself,
clamped to the actuator limits. Thrust, centre aileron and outer elevator hold
their values at engagement. A non-finite measurement or result holds the last
good command.

Gains. The gain in use starts as the FACTORY gain: the model-based LQR-PI gain of
the packaged eta = 5 deg control model with the default weights (``baseline.
factory_gain``), a design-time gain as a manufacturer would ship; it stabilizes the
linearizations from 0 to 19 deg and flies speed changes before any learning. Every
learning run starts from the gain in use and a result changes it only if accepted.
``K0`` (integral action on e plus climb-rate damping on h'; K0 = 0 is not
admissible, irl-notes section 1) is the paper's protocol: with ``learn_from_k0`` a
run's first episode is flown on K0 instead, and while K0 itself is the gain in use
(no model given) speed changes are refused: it has no feedback on the dihedral. In
BASELINE mode the model-based LQR-PI gain flies.

Repeated learning (not in the paper): a learning run is one episode from the
gain in use followed by ``refine_stages`` episodes, each from the gain the
previous one learned.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np

from autopilot.boundary import DESIGN_INPUT_IDX, LEARNER_STATE_IDX, Burst, Measurement
from autopilot.episode import AntitheticEpisode, AntitheticSettings, Episode, EpisodeSettings
from autopilot.hold_estimator import HoldEstimator
from autopilot.learning.algorithm2 import RateDrivenFilters, measured_cost, model_cost
from autopilot.learning.antithetic import AntitheticPlan, measured_derivative_rows, sub_sample_rows
from autopilot.learning.quadrature import running_weights
from autopilot.learning.results import GainHolder, LearningResult
from autopilot.learning.state_filters import StateVariableFilters
from autopilot.modes import ModeMachine
from autopilot.outcome import Outcome
from autopilot.steadiness import SteadinessMonitor, SteadySignal
from hfa_bus import AutopilotMode, LearningPhase
from hfa_bus.units import FT_TO_M, M_TO_FT

N_STATES = len(LEARNER_STATE_IDX)
"""Plant states the learner sees: x_c = [V, alpha, h, theta, q, eta, eta_dot]."""
SVF_DEFAULT_RAD_S = 10.0
"""Corner of the state-variable filters when the sensors leave derivatives out."""
EXCURSION_LOWPASS_S = 0.25
"""Time constant of the low-pass through which the excursion stop sees V and the dihedral."""
EXCURSION_NOISE_S = 5.0
"""Time constant over which the excursion stop estimates the readings' noise variance."""
EXCURSION_NOISE_SIGMAS = 3.0
"""The stop's limits are lowered by this many sigma of the low-passed readings' noise: on
``typical`` (2 mrad) 0.07 deg of the dihedral's 0.5, so the aircraft, not the reading,
stays within 0.5 (a stop at the reading's 0.50 let the truth reach 0.505)."""
A2_ORDER = 6
"""Algorithm 2's filter order: the paper's 6-state design model (no h). With the altitude
(order 7) the 297-column data were rank deficient (294..296): h is barely observable
from V (the parameterization's M_bar has condition 4e7)."""
N_CTRL = 2
TRIM_SETPOINT_TOL_FT_S = 0.01
FILTER_REALIZATION = "scaled_companion"
"""Algorithm 2's filter form: about 1e4x better conditioned data than a chain of lags."""
MIN_ROWS_PER_UNKNOWN = 1.8
"""Least-squares rows per unknown a window must give (228 unknowns -> 411 intervals)."""


@dataclass(frozen=True)
class ControlSettings:
    """Everything the core needs, in the learner's imperial units (see ``from_parameters``)."""

    algorithm: int = 1
    q_diag: tuple[float, ...] = (1.0, 1.0, 1e-2, 1.0, 1.0, 1.0, 1.0, 10.0)
    r_diag: tuple[float, ...] = (1.0, 1.0)
    k0_integral: tuple[float, float] = (0.006, 0.005)
    k0_climb: tuple[float, float] = (0.0, 5e-4)
    """K0's entries on h' (rad/s per ft/s): without them the integral-only K0 leaves the
    altitude mode unstable (+2.3e-4 1/s at 5 deg); with 5e-4 on delta_ec it is -7.1e-3."""
    learn_from_k0: bool = False
    """The paper's protocol: a learning run's first episode flies K0, not the gain in use."""
    excitation_rms: float = 1e-4
    band_rad_s: tuple[float, float] = (0.2, 5.0)
    n_sines: int = 30
    window_s: float = 10.0
    interval_s: float = 0.04
    observer_pole: float = -5.0
    airspeed_min_ft_s: float = 15.0 * M_TO_FT
    airspeed_max_ft_s: float = 30.0 * M_TO_FT
    max_disagreement: float = 0.05
    """Confidence check (``learning/confidence.py``): a gain whose data's halves disagree
    by more than this (relative) is not applied; 0 skips the check."""
    excursion_airspeed_ft_s: float = 0.5 * M_TO_FT
    excursion_eta_rad: float = math.radians(0.5)
    """An excitation that takes V or the dihedral this far from where it started is
    stopped and the run rejected (the learning assumes a small motion about one point)."""
    svf_rad_s: float = 0.0
    """State-variable filters' corner (``learning/state_filters.py``): 0 uses them only
    when the sensors leave derivatives out (then at ``SVF_DEFAULT_RAD_S``)."""
    center_data: bool = False
    """Remove each data column's mean before the solve (noisy sensors: the noise variance
    is a constant offset of every ``int z (x) z`` row, and the identity holds for
    differences of rows)."""
    setpoint_slew_ft_s2: float = 0.0
    """How fast the speed reference moves to a new setpoint (0: at once). The flexible
    wing swings with speed changes: at 5 deg a 1.5 m/s step moves the dihedral to
    -15 deg for a moment, the same change over 15 s to about 1 deg."""
    steady_error_ft_s: float = 0.05
    steady_rate_ft_s2: float = 0.02
    steady_ratio: float = 1.0
    """Steady for learning (``autopilot.steadiness``): the mean of every monitored entry of
    z over ``steady_time_s`` within this many times the rms the episode's excitation will
    cause in it (and |e|, |V'| within the absolute limits above). After an in-flight trim
    move the climb and dihedral rates settle for minutes; learning during that fails."""
    steady_time_s: float = 10.0
    steady_blocks: int = 5
    """The steady window is checked in this many blocks (each block's means within the
    limits): a slow oscillating transient has a small rate near its turning points."""
    u_lower: tuple[float, float] = (-0.2, -1.0)
    u_upper: tuple[float, float] = (0.2, 1.0)
    refine_stages: int = 1
    settle_s: float = 2.0
    seed: int = 0
    a2_model_cost: bool = False
    """Algorithm 2: the paper's Q_bar = M_bar^T Q M_bar (needs the model) instead of the
    model-free cost on e."""
    a2_model_k0: bool = False
    """Algorithm 2: K_bar0 = K_lqr(Q, 100 R) M_bar (needs the model) instead of the
    integral-only K0."""
    method: int = 0
    """0: the paper's IRL (Algorithms 1 and 2); 1: output error on antithetic windows
    (``learning.antithetic``: Algorithm 1's gain from noisy sensors; needs the design
    model as the fit's start)."""
    oe_excitation_rms: float = 1e-3
    oe_w_min_rad_s: float = 0.2
    """Output error's excitation: rms per input and lowest frequency (the highest is
    ``band_rad_s``'s); the tones below 0.5 rad/s move the dihedral most, and carry what
    the gain needs (``parameters.py``)."""
    oe_window_s: float = 240.0
    oe_gap_s: float = 30.0
    oe_max_gap: float = 1e-2
    """Output error: each window's length, the quiet gap between them, and the bar on the
    new gain's expected cost gap over the fit's uncertainty (``learning.antithetic``)."""
    hold_estimator: bool = False
    """The hold's z from a Kalman filter of every sensor (``hold_estimator.py``) instead of
    the measured (or state-filtered) derivatives: on noisy sensors the integrated noise
    of V' and h' otherwise wanders the dihedral (Algorithm 1 with a design model only)."""
    hold_estimator_q: float = 1.0
    """Its process noise, times ``hold_estimator.PROCESS_STD``."""
    baseline_K: np.ndarray | None = field(default=None, compare=False)
    m_bar: np.ndarray | None = field(default=None, compare=False)
    """Algorithm 2: the model's M_bar of Lemma 2 (z = M_bar z_bar; ``baseline.with_model``)."""
    k0_model: np.ndarray | None = field(default=None, compare=False)
    """The model-based K_bar0 when ``a2_model_k0`` (filled by ``baseline.with_model``)."""
    factory_K: np.ndarray | None = field(default=None, compare=False)
    """Algorithm 1's factory gain (``baseline.factory_gain``); None without a model."""
    oe_model: tuple | None = field(default=None, compare=False)
    """``(A, B, C)`` of the packaged control model: output error's start (``with_model``)."""

    @property
    def run_excitation_rms(self) -> float:
        """The excitation a learning run flies (the method's own)."""
        return self.oe_excitation_rms if self.method == METHOD_OE else self.excitation_rms

    def n_z(self) -> int:
        return N_STATES + 1 if self.algorithm == 1 else N_CTRL * A2_ORDER + A2_ORDER + 1

    def a2_q_diag(self) -> tuple[float, ...]:
        """Algorithm 2's weights on the design model's z = [x_p'; e] (no h' entry)."""
        h = LEARNER_STATE_IDX.index(2)
        return self.q_diag[:h] + self.q_diag[h + 1:]

    def state_feedback_view(self, K: np.ndarray) -> np.ndarray | None:
        """The 2 x 8 gain on z = [x_c'; e] that ``K`` amounts to: ``K`` itself (Algorithm 1)
        or ``K_bar M_bar^+`` (Algorithm 2, exact when K_bar = K M_bar; needs the model; its
        design model has no h, so the h' column is 0)."""
        K = np.asarray(K, float)
        if self.algorithm == 1:
            return K
        if self.m_bar is None:
            return None
        return np.insert(K @ np.linalg.pinv(self.m_bar), LEARNER_STATE_IDX.index(2), 0.0, axis=1)

    def initial_gain(self) -> np.ndarray:
        """K0: the model-based K_bar0 if chosen and available (Algorithm 2), else integral
        action on e plus climb-rate damping on h' (Algorithm 1; Algorithm 2's z_bar has no
        h', so its model-free K0 is integral-only)."""
        if self.algorithm == 2 and self.a2_model_k0 and self.k0_model is not None:
            return np.array(self.k0_model, float)
        K0 = np.zeros((N_CTRL, self.n_z()))
        K0[:, -1] = self.k0_integral
        if self.algorithm == 1:
            K0[:, LEARNER_STATE_IDX.index(2)] = self.k0_climb
        return K0

    def start_gain(self) -> tuple[np.ndarray, str]:
        """The gain a vehicle without a learned gain flies, and its name: the factory gain
        (Algorithm 1, with a model), the model-based K_bar0 (Algorithm 2), else K0."""
        if self.algorithm == 1 and self.factory_K is not None:
            return np.array(self.factory_K, float), GAIN_FACTORY
        K0 = self.initial_gain()
        if self.algorithm == 2 and self.a2_model_k0 and self.k0_model is not None:
            return K0, GAIN_FACTORY
        return K0, GAIN_K0


METHOD_IRL = 0
METHOD_OE = 1
GAIN_K0 = "K0"
GAIN_FACTORY = "factory"
GAIN_LEARNED = "learned"


NOT_BETTER_TOL = 1e-3
"""Relative tolerance of the value check in ``worse_than_in_use``."""


def worse_than_in_use(result: LearningResult) -> LearningResult:
    """Reject an accepted result whose own data say it is worse than the gain in use.

    Policy iteration (Kleinman; seed paper Lemma 1) makes the value matrices decrease,
    P* <= P_(i+1) <= P_i, and P_0 is the data's evaluation of the gain in use. A final
    trace(P) above trace(P_0) (beyond a small tolerance) means the data do not support the
    monotone improvement the algorithm guarantees, so the new gain is not applied. This is
    model-free. Seen with repeated episodes from an already near-optimal gain: accepted
    gains with cost gaps up to 4.4 before this check.
    """
    if not result.accepted or len(result.P_history) < 2:
        return result
    first = float(np.trace(result.P_history[0]))
    last = float(np.trace(result.P_history[-1]))
    if math.isfinite(first) and math.isfinite(last) and last <= first * (1.0 + NOT_BETTER_TOL):
        return result
    return dataclasses.replace(
        result, accepted=False, reason_code="not_better",
        reason=f"data say the new gain is no better (trace P {last:.4g} vs {first:.4g})")


class AutopilotCore:
    """Modes, control law and learning episodes of one autopilot (no clock, no bus)."""

    def __init__(self, settings: ControlSettings, setpoint_ft_s: float = 68.0,
                 learned_K: np.ndarray | None = None) -> None:
        self.s = settings
        self.K0 = settings.initial_gain()
        K_start, self.gain_source = settings.start_gain()
        self.gain = GainHolder(K_start)
        """The gain in use (outside BASELINE); ``gain_source`` says where it came from."""
        if learned_K is not None and np.shape(learned_K) == self.K0.shape:
            self.gain = GainHolder(learned_K)
            self.gain_source = GAIN_LEARNED
        self.modes = ModeMachine(has_learned_gain=self.gain_source == GAIN_LEARNED)
        self._behaviour_K: np.ndarray | None = None
        """K0 while a run's first episode flies it (``learn_from_k0``), else None."""
        self.setpoint_ft_s = float(setpoint_ft_s)
        """The speed asked for (a ground station's setpoint)."""
        self.reference_ft_s = float(setpoint_ft_s)
        """The speed flown to: moves to ``setpoint_ft_s`` at ``setpoint_slew_ft_s2``."""
        self.trim_setpoint_ft_s = float(setpoint_ft_s)
        """The speed K0 can hold (the trim it engaged at)."""
        self.filters = (RateDrivenFilters(A2_ORDER, N_CTRL, 1, settings.observer_pole,
                                          FILTER_REALIZATION)
                        if settings.algorithm == 2 else None)
        self._v_data_ft_s = math.nan
        """Algorithm 2's data airspeed: the integral of V' over the excitation (see step)."""
        self._v_rate_last = 0.0
        self.episode: Episode | AntitheticEpisode | None = None
        self.last_result: LearningResult | None = None
        self.events: list[str] = []
        self._u: np.ndarray | None = None  # last command, 5 inputs
        self._engaged = False
        self._last_t: float | None = None
        self._monitored = _MONITORED[settings.algorithm]
        self._steadiness = SteadinessMonitor(
            tuple(SteadySignal(name, math.inf, unit) for name, unit, _ in self._monitored),
            settings.steady_time_s, blocks=settings.steady_blocks)
        self.response_per_rms = np.array([r for *_, r in self._monitored], float)
        self._exc_sq = np.zeros(len(self._monitored))
        self._exc_n = 0
        """Expected rms of each monitored signal per unit excitation rms; updated from each
        episode's own data (model-free), initially the figures measured at 5 deg."""
        self.tracking_error_ft_s = math.nan
        self.gain_updates = 0
        self.episodes = 0
        self.manual = False
        """MANUAL: the controller is off and the last command is held (open loop)."""
        self._stage = 0
        self._run_applied = False
        self._next_stage_t: float | None = None

    # -- requests (from MAVLink or tests) -----------------------------------------------
    def set_setpoint(self, v_ft_s: float) -> Outcome:
        if not math.isfinite(v_ft_s):
            return Outcome.denied("setpoint is not a finite number")
        lo, hi = self.s.airspeed_min_ft_s, self.s.airspeed_max_ft_s
        if not lo <= v_ft_s <= hi:
            return Outcome.denied(f"setpoint {v_ft_s:.2f} ft/s outside {lo:.2f}..{hi:.2f} ft/s")
        if self.modes.mode is AutopilotMode.LEARNING:
            return Outcome.denied("learning: setpoint held until it ends")
        if (self.modes.mode is not AutopilotMode.BASELINE and self.gain_source == GAIN_K0
                and abs(v_ft_s - self.trim_setpoint_ft_s) > TRIM_SETPOINT_TOL_FT_S):
            # K0 has no feedback on the dihedral: off the trim speed the nonlinear VFA's
            # dihedral grows into the unstable range and the aircraft departs (even a
            # 0.005 ft/s^2 ramp to +2.5 ft/s departs after 300 s, measured).
            return Outcome.denied("K0 holds trim speed only: learn first")
        self.setpoint_ft_s = float(v_ft_s)
        self._steadiness.reset()
        return Outcome.ok()

    def steady(self) -> tuple[bool, str]:
        """Whether a learning run may start now, and if not why (``autopilot.steadiness``)."""
        limits = self.s.steady_ratio * self.s.run_excitation_rms * self.response_per_rms
        limits[-2] = min(limits[-2], self.s.steady_rate_ft_s2)  # V' (absolute: flying well)
        limits[-1] = min(limits[-1], self.s.steady_error_ft_s)  # e
        self._steadiness.limits = limits
        est = self._hold_est
        if self._hold_filter_wanted() and (est is None or est.failure is None) and not (
                est is not None and est.running):
            # the law changes when the filter takes over; the steady window restarts then
            # (``_estimated_z``), so steady means steady under the filter's law
            return False, "the hold filter is starting"
        return self._steadiness.verdict()

    def wants_bursts(self) -> bool:
        """Whether the steps need the plant's ``SensorBurst`` (the sub-samples of a step).

        Algorithm 2's rate-driven filters and the state-variable filters are stepped through
        every sub-sample all the time; Algorithm 1 on full state uses them only for a
        learning run's integrals (idle flight needs the step's end only, which ``Sensors``
        carries). The service subscribes accordingly, and the plant publishes bursts only
        while somebody subscribes: half the per-step messages of an idle vehicle (issue 13).
        """
        return (self.filters is not None or self.s.svf_rad_s > 0 or self._missing_derivatives
                or self.modes.mode is AutopilotMode.LEARNING)

    _missing_derivatives: bool = False

    def _learn_response(self) -> None:
        """Keep the rms each monitored signal had during the episode just finished, per
        unit excitation rms (the next steadiness limits; model-free)."""
        n = self._exc_n
        rms_exc = self.s.run_excitation_rms
        if n == 0 or not rms_exc > 0:
            return
        rms = np.sqrt(self._exc_sq / n) / rms_exc
        if np.all(np.isfinite(rms)) and np.all(rms > 0):
            self.response_per_rms = rms

    def start_learning(self, t_s: float | None = None) -> Outcome:
        """Start a learning run: one episode from the gain in use (or from K0 with
        ``learn_from_k0``), then ``refine_stages`` episodes each from the gain the previous
        one learned. The run is one request: one progress, one final result."""
        if self.manual:
            return Outcome.denied("MANUAL: switch to GUIDED before learning")
        if self.s.method == METHOD_OE and self.s.algorithm != 1:
            return Outcome.denied("output error (IRL_METHOD 1) learns on full state: "
                                  "set IRL_ALGO 1")
        if self.s.method == METHOD_OE and self.s.oe_model is None:
            return Outcome.denied("output error needs the design model to start its fit")
        if self.s.method == METHOD_OE and not self.s.oe_w_min_rad_s < self.s.band_rad_s[1]:
            return Outcome.denied(f"output error's band is empty: OE_W_MIN "
                                  f"{self.s.oe_w_min_rad_s:g} rad/s is not below EXC_W_MAX "
                                  f"{self.s.band_rad_s[1]:g}")
        ok, why = self.steady()
        outcome = self.modes.request_learning(ok, why)
        if outcome.accepted:
            self.episodes += 1
            self._stage = 0
            self._run_applied = False
            self._next_stage_t = None
            self._behaviour_K = self.K0.copy() if self.s.learn_from_k0 else None
            self._begin_episode()
        return outcome

    @property
    def run_applied(self) -> bool:
        """Whether the current (or last) learning run applied a gain in any stage."""
        return self._run_applied

    @property
    def stages(self) -> int:
        return 1 + self.s.refine_stages

    def _begin_episode(self) -> None:
        s = self.s
        if s.method == METHOD_OE:
            self._begin_antithetic()
            return
        k = max(1, round(s.interval_s / self._h()))
        n = max(1, round(s.window_s / (k * self._h())))
        n_z = s.n_z()
        unknowns = n_z * (n_z + 1) // 2 + N_CTRL * n_z
        n_min = math.ceil(MIN_ROWS_PER_UNKNOWN * unknowns)
        if n < n_min:  # e.g. Algorithm 2's 228 unknowns: a longer window, said in the event
            self.events.append(f"window extended to {n_min * k * self._h():.1f} s for "
                               f"{unknowns} unknowns")
            n = n_min
        self._exc_sq = np.zeros(len(self._monitored))
        self._exc_n = 0
        self._exc_origin = None
        seed = s.seed + 1000 * self.episodes + self._stage
        self.episode = Episode(EpisodeSettings(
            s.algorithm, s.n_z(), N_CTRL, self._h(), k, n, s.excitation_rms, s.band_rad_s,
            s.n_sines, seed), self._last_t or 0.0)
        what = "learning started" if self._stage == 0 else "refinement started"
        self.events.append(f"{what} (Algorithm {s.algorithm}, stage {self._stage + 1}/"
                           f"{self.stages}, {self.episode.settings.window_s:.1f} s)")

    def _begin_antithetic(self) -> None:
        s = self.s
        h = self._h()
        plan = AntitheticPlan(max(1, round(s.oe_window_s / h)), max(0, round(s.oe_gap_s / h)))
        self._exc_sq = np.zeros(len(self._monitored))
        self._exc_n = 0
        self._exc_origin = None
        A, B, C = s.oe_model
        seed = s.seed + 1000 * self.episodes + self._stage
        self.episode = AntitheticEpisode(AntitheticSettings(
            N_CTRL, h, plan, s.oe_excitation_rms, (s.oe_w_min_rad_s, s.band_rad_s[1]),
            s.n_sines, seed,
            np.asarray(A, float), np.asarray(B, float), np.asarray(C, float), s.oe_max_gap))
        what = "learning started" if self._stage == 0 else "refinement started"
        self.events.append(f"{what} (output error, stage {self._stage + 1}/{self.stages}: "
                           f"+w {plan.window_steps * h:.0f} s, quiet {plan.gap_steps * h:.0f} s,"
                           f" -w {plan.window_steps * h:.0f} s)")

    def _record_antithetic(self, ep: AntitheticEpisode, m: Measurement,
                           burst: Burst | None) -> None:
        """The readings of the period just ended for an output-error run: every sub-sample
        the burst has (the Sensors sample alone without one), the actuators ramped linearly
        from the last period's end (the plant ramps each command over its period)."""
        has_burst = burst is not None and burst.matches(m)
        if ep.step0 is None:
            if has_burst:  # the sub-samples flow: excite from this period's command on
                ep.begin(m.step)
            return
        if self._prev is None or m.step != self._prev[0] + 1:
            return  # a lost period stays missing (the solve rejects a run with gaps)
        u_now = m.u[_U_P]
        u_start = self._prev[3]
        rows_d = measured_derivative_rows(m.missing_derivatives)
        if has_burst:
            n, h_sub = len(burst.airspeed_ft_s), burst.h_sub_s
            y = sub_sample_rows(m.x, burst.x_dot, burst.airspeed_ft_s, m.missing_derivatives,
                                rows_d)
        else:  # no burst: one reading per period, flagged in the readings as not taken
            n = ep.recorder.n_sub if ep.recorder is not None else 1
            h_sub = ep.h_sub_s if ep.recorder is not None else self._h()
            y = np.full((n, N_STATES + len(rows_d)), np.nan)
            y[-1, :N_STATES] = m.x
            y[-1, N_STATES:] = m.x_dot[list(rows_d)]
        frac = np.arange(1, n + 1) / n
        u = u_start + np.outer(frac, u_now - u_start)
        ep.add_period(m.step, y, u, h_sub, rows_d)

    @property
    def learning_progress(self) -> float:
        """0..1 over the whole run (all stages)."""
        ep = self.episode
        if ep is None:
            return 0.0
        if self.modes.mode is not AutopilotMode.LEARNING:
            return 1.0
        return min(1.0, (self._stage + ep.progress) / self.stages)

    def stop_learning(self) -> Outcome:
        if self.episode is None or self.modes.mode is not AutopilotMode.LEARNING:
            return Outcome.denied("no learning episode is running")
        self._next_stage_t = None
        self._behaviour_K = None
        if self.episode.phase in (LearningPhase.EXCITATION, LearningPhase.SOLVING):
            self.episode.abort("stopped by request")
        self.modes.learning_finished(applied=self._run_applied)
        self.events.append("learning stopped; " + ("gain of the last accepted stage kept"
                                                   if self._run_applied else
                                                   "previous gain kept"))
        return Outcome.ok()

    def request_baseline(self) -> Outcome:
        if self.s.baseline_K is None:
            return Outcome.denied("no model: the baseline LQR-PI needs a design model")
        return self.modes.request_baseline()

    def request_hold(self) -> Outcome:
        outcome = self.modes.request_hold()
        if outcome.accepted:
            self.manual = False
            self._engaged = False  # re-engage bumplessly from the actuators as they are
        return outcome

    def request_manual(self) -> Outcome:
        if self.modes.mode is AutopilotMode.LEARNING:
            return Outcome.denied("learning in progress: stop it first")
        self.manual = True
        return Outcome.ok()

    def reconfigure(self, settings: ControlSettings) -> Outcome:
        """New settings (from parameters) for the next episode; refused while learning
        or if they change the algorithm's gain size while a learned gain is in use."""
        if self.modes.mode is AutopilotMode.LEARNING:
            return Outcome.denied("learning in progress: settings apply after it")
        if settings.n_z() != self.s.n_z():
            return Outcome.denied("changing the algorithm needs a restart")
        self.K0 = settings.initial_gain()
        if self.gain_source != GAIN_LEARNED:
            K_start, self.gain_source = settings.start_gain()
            self.gain = GainHolder(K_start)
        self.s = settings
        return Outcome.ok()

    # -- learning hand-off --------------------------------------------------------------
    def pending_solve(self):
        """(data, Q, R, K0) for the solver once the window is full, else None."""
        ep = self.episode
        if ep is None or ep.phase is not LearningPhase.SOLVING or ep.result is not None:
            return None
        if isinstance(ep, AntitheticEpisode):
            return (ep.data(), np.diag(self.s.q_diag), np.diag(self.s.r_diag),
                    self.gain_in_use())
        if self.s.algorithm == 1:
            Q = np.diag(self.s.q_diag)
        elif self.s.a2_model_cost and self.s.m_bar is not None:
            Q = model_cost(np.diag(self.s.a2_q_diag()), self.s.m_bar)  # paper's M_bar^T Q M_bar
        else:  # model-free cost on the measured error and the control rate
            Q = measured_cost(A2_ORDER, N_CTRL, 1, error_weight=self.s.q_diag[-1])
        data = ep.data()
        if self.s.center_data or self._svf is not None:
            data = data.centered()
        return data, Q, np.diag(self.s.r_diag), self.gain_in_use()

    def finish_learning(self, result: LearningResult) -> bool:
        """Apply an accepted result; keep the gain in use otherwise. Returns applied.

        After an accepted stage with refinement stages left, the next episode starts
        once the loop has settled for ``settle_s`` under the new gain; a rejected
        refinement ends the run keeping the gain of the last accepted stage.
        """
        ep = self.episode
        if (ep is None or ep.phase is not LearningPhase.SOLVING
                or self.modes.mode is not AutopilotMode.LEARNING):
            # stopped, aborted or failsafe while solving: the result is discarded
            self.events.append("learning result discarded: the episode had ended")
            return False
        result = worse_than_in_use(result)
        if result.accepted:  # a rejected episode's data may be mostly transient
            self._learn_response()
        self._behaviour_K = None  # K0 flew the first episode only (learn_from_k0)
        ep.finish(result)
        self.last_result = result
        applied = self.gain.offer(result)
        label = "learned gain" if self._stage == 0 else "refined gain"
        if applied:
            self.gain_updates += 1
            self._run_applied = True
            self.gain_source = GAIN_LEARNED
            self.events.append(f"{label} applied ({result.iterations} it, "
                               f"rank {result.rank}/{result.n_unknowns})")
        else:
            self.events.append(f"{'learning' if self._stage == 0 else 'refinement'} "
                               f"rejected: {result.reason}")
        if applied and self._stage + 1 < self.stages:
            self._stage += 1
            self._next_stage_t = (self._last_t or 0.0) + self.s.settle_s
            return applied
        self.modes.learning_finished(self._run_applied)
        return applied

    def _maybe_next_stage(self, t_s: float) -> None:
        if (self._next_stage_t is not None and t_s >= self._next_stage_t
                and self.modes.mode is AutopilotMode.LEARNING):
            self._next_stage_t = None
            self._begin_episode()

    # -- the control step ---------------------------------------------------------------
    def _h(self) -> float:
        return self._dt if getattr(self, "_dt", None) else 0.01

    def gain_in_use(self) -> np.ndarray:
        """The gain flying now: the baseline in BASELINE, K0 during a ``learn_from_k0``
        run's first episode, else the gain holder's."""
        if self.modes.mode is AutopilotMode.BASELINE and self.s.baseline_K is not None:
            return self.s.baseline_K
        if self._behaviour_K is not None and self.modes.mode is AutopilotMode.LEARNING:
            return self._behaviour_K
        return self.gain.K

    def sensors_lost(self) -> None:
        self.modes.sensors_lost()
        self._behaviour_K = None
        if self.episode is not None and self.episode.phase is LearningPhase.EXCITATION:
            self.episode.abort("sensors lost")
            self.events.append("learning aborted: sensors lost")
        self._engaged = False

    def step(self, m: Measurement, burst: Burst | None = None) -> np.ndarray | None:
        """One control step: the 5-input command (imperial), or None if nothing to send.

        ``burst`` holds the sub-samples of the step that just ended (``SensorBurst``);
        without it the step is one panel from its two end samples (trapezoid: far less
        accurate learning, see ``learning.panels``).
        """
        if not m.usable or (self.s.algorithm == 1 and not m.full_state):
            return self._u  # hold the last good command
        if self.manual and self._engaged:
            self.modes.sensors_ok()
            self._last_t = m.t_s
            self.tracking_error_ft_s = m.x[0] - self.setpoint_ft_s
            self.reference_ft_s = float(m.x[0])  # re-engage at the speed flown
            return self._u.copy()
        if self._last_t is not None:
            dt = m.t_s - self._last_t
            if 0 < dt < 1.0:
                self._dt = dt
        self.modes.sensors_ok()
        idx = _U_P
        if not self._engaged:  # bumpless: start from the measured actuator positions
            self._u = m.u.copy()
            self._engaged = True
            self._exc_lowpass = None  # the excursion low-pass restarts from this sample
            self._prev = None
            if self.s.setpoint_slew_ft_s2 > 0 and math.isfinite(m.x[0]):
                self.reference_ft_s = float(m.x[0])  # and ramp from the speed flown
            self._svf = None  # the state-variable filters restart at rest here too
            if self._hold_est is not None:
                self._hold_est.reset()
            if self.filters is not None:
                # The filters run on the rates and start at rest (w = zeta' = 0): the
                # parameterization x_p = M_u zeta_u + M_y zeta_y (Lemma 2) holds for
                # deviations from the trim, and filters at rest on absolute values would
                # start with an error that decays only like (5t)^5 e^(-5t) (irl-notes
                # section 3).
                self.filters.reset()
                self._v_data_ft_s = float(m.x[0])
                self._v_rate_last = float(m.x_dot[0])
        h = self._h()
        self._move_reference(h)
        e = m.x[0] - self.reference_ft_s
        self.tracking_error_ft_s = m.x[0] - self.setpoint_ft_s
        V_step = m.u_rate[idx]
        if self._use_svf(m):
            Z_step, V_step = self._svf_samples(m, burst)
            h_sub = self._svf_h
        else:
            Z_step = self._panel_samples(m, burst, e)
            h_sub = (burst.h_sub_s if burst is not None and len(Z_step) > 2 else h)
        z = Z_step[-1]
        if self.filters is not None:  # the control law uses the measured error
            z = z.copy()
            z[-1] = e
        z_law = self._estimated_z(m, h, z)
        self._maybe_next_stage(m.t_s)
        ep = self.episode
        antithetic = isinstance(ep, AntitheticEpisode)
        if antithetic and ep.phase is LearningPhase.EXCITATION:
            self._record_antithetic(ep, m, burst)
        elif (ep is not None and self._prev is not None and m.step == self._prev[0] + 1
                and ep.phase is LearningPhase.EXCITATION and self._prev[2]):
            ep.add_step(m.step, Z_step, V_step, h_sub)
        exploring = ep is not None and ep.phase is LearningPhase.EXCITATION
        smooth = self._smooth_excursion_signals(m, h, exploring)
        if exploring and self._excursion(m, smooth, h):
            exploring = False
        v = -self.gain_in_use() @ z_law
        if exploring:
            v = v + (ep.exploration_at(m.step) if antithetic else ep.exploration(m.t_s))
        u_new = np.minimum(np.maximum(self._u[idx] + v * h, self._u_lower), self._u_upper)
        if math.isfinite(u_new[0]) and math.isfinite(u_new[1]):
            self._u[idx] = u_new
        if self.s.algorithm == 1:
            monitored = z[_MONITORED_Z]
        else:
            monitored = np.array((m.u_rate[DESIGN_INPUT_IDX[0]], m.u_rate[DESIGN_INPUT_IDX[1]],
                                  m.x_dot[0], e))
        self._steadiness.add(monitored, h)
        if exploring:
            self._exc_sq += monitored * monitored
            self._exc_n += 1
        self._last_t = m.t_s
        self._prev = (m.step, Z_step[-1], exploring, m.u[idx].copy())
        return self._u.copy()

    def _smooth_excursion_signals(self, m: Measurement, h: float,
                                  exploring: bool = False) -> tuple[float, float]:
        """V and the dihedral through a first-order low-pass (``EXCURSION_LOWPASS_S``),
        every step, so that the excursion stop judges the aircraft, not a noisy sample:
        on the ``typical`` sensors single samples of the pitot (0.1 m/s rms) moved 0.54
        m/s from the start while the airspeed moved 0.01 m/s, and stopped the run. The
        filter leaves sqrt(h / (2 tau)) = 0.14 of the noise (0.014 m/s, 0.3 mrad). The
        readings' noise is estimated here too, in the hold only (what the excitation moves
        is not noise), for the stop's margin (``_excursion_margin``)."""
        x = (float(m.x[0]), float(m.x[5]) if m.full_state else math.nan)
        lp = self._exc_lowpass
        if lp is None:
            self._exc_lowpass = x
            self._exc_noise_var = (0.0, 0.0)
            return x
        a = min(1.0, h / EXCURSION_LOWPASS_S)
        b = 0.0 if exploring else min(1.0, h / EXCURSION_NOISE_S)
        # what the low-pass takes out of a reading is (nearly all) the reading's noise
        self._exc_noise_var = tuple(
            vi + b * ((xi - li) ** 2 - vi) if math.isfinite(xi - li) else vi
            for xi, li, vi in zip(x, lp, self._exc_noise_var, strict=True))
        # a channel that was not finite (no dihedral in output-only flight) restarts
        self._exc_lowpass = tuple(
            li + a * (xi - li) if math.isfinite(li) else xi for xi, li in zip(x, lp, strict=True))
        return self._exc_lowpass

    def _excursion_margin(self, k: int, h: float) -> float:
        """What the low-pass's noise may add to a move from the origin, channel ``k``:
        ``EXCURSION_NOISE_SIGMAS`` sigma of the difference of two low-passed readings,
        ``sigma sqrt(2 a / (2 - a))`` for white noise of std sigma (``a = h / tau``)."""
        a = min(1.0, h / EXCURSION_LOWPASS_S)
        return EXCURSION_NOISE_SIGMAS * math.sqrt(self._exc_noise_var[k] * 2.0 * a / (2.0 - a))

    def _excursion(self, m: Measurement, smooth: tuple[float, float], h: float) -> bool:
        """Stop an excitation that moved V or the dihedral too far (and say so)."""
        if self._exc_origin is None:
            self._exc_origin = smooth
            return False
        v0, eta0 = self._exc_origin
        dv = abs(smooth[0] - v0)
        deta = abs(smooth[1] - eta0) if m.full_state else 0.0
        # judged with the noise's margin, so that the aircraft stays within the limits
        v_limit = max(0.0, self.s.excursion_airspeed_ft_s - self._excursion_margin(0, h))
        eta_limit = max(0.0, self.s.excursion_eta_rad - self._excursion_margin(1, h))
        if dv <= v_limit and not deta > eta_limit:
            return False
        what = (f"airspeed moved {dv * FT_TO_M:.2f} m/s (limit {v_limit * FT_TO_M:.2f} on "
                "these sensors)" if dv > v_limit else
                f"dihedral moved {math.degrees(deta):.2f} deg (limit "
                f"{math.degrees(eta_limit):.2f} on these sensors)")
        self.episode.abort(f"excitation stopped: {what}")
        self.events.append(f"learning rejected: excitation stopped: {what}")
        self._behaviour_K = None
        self._next_stage_t = None
        self.modes.learning_finished(self._run_applied)
        return True

    # -- noisy sensors: the hold's Kalman filter (hold_estimator.py) -----------------------
    def _estimated_z(self, m: Measurement, h: float, z: np.ndarray) -> np.ndarray:
        """The law's z: the filter's ``[x'; V_hat - V_ref]`` when ``hold_estimator`` is on
        (Algorithm 1, a design model) and the filter runs; else the data's z."""
        if not self._hold_filter_wanted():
            self._hold_est = None
            return z
        est = self._hold_est
        if est is None or est.q_scale != self.s.hold_estimator_q:
            A, B, _ = self.s.oe_model
            est = self._hold_est = HoldEstimator(A, B, self.s.hold_estimator_q)
        failure = est.failure
        w = est.update(m.x, m.x_dot, m.u_rate[_U_P], m.missing_derivatives, h)
        if est.failure is not None and failure is None:
            self.events.append(f"hold filter not used: {est.failure}")
        if w is None:  # starting, failed or restarted (a skipped sample keeps it in charge)
            self._hold_est_in_charge = self._hold_est_in_charge and est.running
            return z
        if not self._hold_est_in_charge:
            self._hold_est_in_charge = True
            self._steadiness.reset()  # what was steady under the measured z proves nothing
            self.events.append(f"hold filter in charge: {est.noise_summary()}")
        return np.concatenate([w, [est.airspeed_ft_s - self.reference_ft_s]])

    def _hold_filter_wanted(self) -> bool:
        return bool(self.s.hold_estimator and self.s.algorithm == 1 and self.s.oe_model)

    _hold_est: HoldEstimator | None = None
    _hold_est_in_charge: bool = False
    """The filter gave the law's z at the last step (its take-over is said once)."""

    # -- noisy sensors: state-variable filters (learning/state_filters.py) --------------
    def _use_svf(self, m: Measurement) -> bool:
        """Filter every channel when the sensors leave derivatives out (or when asked)."""
        self._missing_derivatives = bool(m.missing_derivatives)
        return self.s.algorithm == 1 and (self.s.svf_rad_s > 0 or self._missing_derivatives)

    def _svf_samples(self, m: Measurement, burst: Burst | None):
        """``(Z, V)``: the filtered z and v at the start of the step just ended, its
        sub-samples and its end (the filters are stepped through the sub-samples: burst
        values where the burst has them, the two Sensors samples interpolated otherwise).

        Channels: the 7 states, the 7 derivatives (0 where not measured), e, v (2). z takes
        a measured derivative filtered, or else the derivative of the filtered state;
        theta' is the filtered q and eta' the filtered eta_dot (the kinematics).
        """
        lam = self.s.svf_rad_s if self.s.svf_rad_s > 0 else SVF_DEFAULT_RAD_S
        xd = np.where(np.isfinite(m.x_dot), m.x_dot, 0.0)
        v = m.u_rate[_U_P]
        now = np.concatenate([m.x, xd, [m.x[0] - self.reference_ft_s], v])
        f = self._svf
        if f is None or f.lam != lam or not f.started or self._svf_prev is None:
            f = self._svf = StateVariableFilters(len(now), lam)
            f.reset(np.concatenate([m.x, xd, [now[14]], np.zeros(2)]))
            self._svf_prev = now
            self._svf_h = self._h()
            z = self._svf_z(m)
            return np.vstack([z, z]), np.zeros((2, 2))
        ok = burst is not None and burst.matches(m)
        n = len(burst.airspeed_ft_s) if ok else 1
        h_sub = burst.h_sub_s if ok else self._h()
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
            if ok:
                s_j[0] = burst.airspeed_ft_s[j]
                bxd = burst.x_dot[j]
                s_j[7:14] = np.where(np.isfinite(bxd), bxd, 0.0)
                s_j[14] = burst.airspeed_ft_s[j] - self.reference_ft_s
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

    _exc_origin: tuple[float, float] | None = None
    _exc_lowpass: tuple[float, float] | None = None
    _exc_noise_var: tuple[float, float] = (0.0, 0.0)
    _svf: StateVariableFilters | None = None
    _svf_prev: np.ndarray | None = None
    _svf_h: float = 0.01

    def _move_reference(self, h: float) -> None:
        gap = self.setpoint_ft_s - self.reference_ft_s
        slew = self.s.setpoint_slew_ft_s2
        if gap == 0.0:
            return
        if not slew > 0 or abs(gap) <= slew * h:
            self.reference_ft_s = self.setpoint_ft_s
        else:
            self.reference_ft_s += math.copysign(slew * h, gap)

    def _panel_samples(self, m: Measurement, burst: Burst | None, e: float) -> np.ndarray:
        """z (or z_bar) at the start of the step just ended, its sub-samples, and now.

        Algorithm 2: advances the rate-driven filters through the sub-samples (the actuator
        rate is constant over the step: the plant ramps each command) and builds the data's
        error from the integral of V' across them (fourth-order running weights), anchored
        to the measured V whenever no excitation is running. Within an excitation the data's
        V then agrees with the rates the filters see to quadrature accuracy, where the
        measured V carries rounding of its own (V = 68 ft/s against deviations of 1e-7).
        """
        ok = burst is not None and burst.matches(m)
        v_cmd = self.reference_ft_s
        if self.filters is None:
            n = len(burst.airspeed_ft_s) if ok else 1
            Z = np.empty((n + 1, N_STATES + 1))
            if ok:
                Z[1:, :N_STATES] = burst.x_dot[:, _X_P]
                Z[1:, N_STATES] = burst.airspeed_ft_s - v_cmd
            else:
                Z[1, :N_STATES] = m.x_dot[_X_P]
                Z[1, N_STATES] = e
            Z[0] = self._prev[1] if self._prev is not None else Z[1]
            return Z
        rows = self._filter_rows(m, burst if ok else None, v_cmd)
        Z = np.empty((len(rows) + 1, rows.shape[1]))
        Z[1:] = rows
        Z[0] = self._prev[1] if self._prev is not None else rows[0]
        return Z

    def _filter_rows(self, m: Measurement, burst: Burst | None, v_cmd: float) -> np.ndarray:
        h = self._h()
        u_end = m.u[_U_P]
        u_start = self._prev[3] if self._prev is not None else u_end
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
        rows = np.empty((n, f.n_z_bar))
        for j in range(n):
            f.step(u_rate, v_rates[j + 1], h_sub)
            rows[j, :-1] = f.W.ravel()
        rows[:, -1] = v_sub - v_cmd
        ep = self.episode
        exciting = ep is not None and ep.phase is LearningPhase.EXCITATION
        self._v_data_ft_s = float(v_sub[-1]) if exciting else float(m.x[0])
        self._v_rate_last = float(v_rates[-1])
        return rows

    _dt: float | None = None
    _prev: tuple | None = None

    @property
    def _u_lower(self) -> np.ndarray:
        return self._limits()[0]

    @property
    def _u_upper(self) -> np.ndarray:
        return self._limits()[1]

    def _limits(self) -> tuple[np.ndarray, np.ndarray]:
        lim = self.__dict__.get("_lim")
        if lim is None or lim[0] is not self.s:
            lim = (self.s, np.array(self.s.u_lower, float), np.array(self.s.u_upper, float))
            self.__dict__["_lim"] = lim
        return lim[1], lim[2]


_MONITORED = {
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
"""z entries in ``_MONITORED[1]`` order (V' and e last, for the absolute limits)."""

_U_P = slice(DESIGN_INPUT_IDX[0], DESIGN_INPUT_IDX[-1] + 1)
"""u_p = [delta_ao, delta_ec] as a slice of the 5 inputs (contiguous: no copy to index)."""
assert tuple(range(5))[_U_P] == DESIGN_INPUT_IDX
_X_P = np.array(LEARNER_STATE_IDX)


@functools.lru_cache(maxsize=8)
def _running_weights(n: int) -> np.ndarray:
    return running_weights(n)
