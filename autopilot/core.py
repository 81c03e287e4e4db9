"""The autopilot's control and learning logic (pure: measurements in, commands out).

Control law (seed paper eq. (20) in velocity form, ``docs/theory/irl.md`` section 1): with
e = V - V_ref the control rate is v = -K z (+ the excitation while learning), and the
command u_p = [delta_ao, delta_ec] integrates it, u_p(k) = u_p(k-1) + v h
(``autopilot.controller``). That needs no trim values, starts bumplessly from the measured
actuator positions, and cannot wind up: the integrated quantity is the command itself,
clamped to the actuator limits. Thrust, centre aileron and outer elevator hold their values
at engagement. A non-finite measurement or result holds the last good command.

This module keeps the requests and the order of a control step; each job has its room:

- ``autopilot.z_sources``: where z comes from (measured, state-variable filters, Algorithm 2's
  filters, the hold filter), ``z = [x_c'; e]`` (Algorithm 1) or ``z_bar`` (Algorithm 2);
- ``autopilot.gains``: which gain flies and the one rule by which a learned gain replaces it;
- ``autopilot.learning_run`` and ``autopilot.methods``: a learning run's life and the methods
  (IRL Algorithms 1 and 2, output error) behind one interface;
- ``autopilot.guards``: steady enough to learn, and the excursion stop;
- ``autopilot.modes``: the mode machine.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.boundary import Burst, Measurement
from autopilot.controller import integrate_rate
from autopilot.gains import GAIN_K0, GainBook
from autopilot.guards import ExcursionStop, SteadyGuard
from autopilot.learning.results import GainHolder, LearningResult
from autopilot.learning_run import LearningRun
from autopilot.methods import SolveJob
from autopilot.modes import ModeMachine
from autopilot.outcome import Outcome
from autopilot.settings import ControlSettings
from autopilot.z_sources import U_P, LastStep, ZSources
from hfa_bus import AutopilotMode

TRIM_SETPOINT_TOL_FT_S = 0.01
"""How far from the trim speed K0 is asked to fly (it holds the trim speed only)."""
DEFAULT_STEP_S = 0.01
"""The control step assumed before two samples have shown it."""


class AutopilotCore:
    """Modes, control law and learning runs of one autopilot (no clock, no bus)."""

    def __init__(self, settings: ControlSettings, setpoint_ft_s: float = 68.0,
                 learned_K: np.ndarray | None = None) -> None:
        self._s = settings
        self.events: list[str] = []
        """What happened, for the ground station (drained by the service)."""
        self.gains = GainBook(settings, learned_K)
        self.modes = ModeMachine(has_learned_gain=self.gains.learned)
        self.run = LearningRun(settings, self.gains, self.modes, self.events)
        self.z = ZSources(settings, self.events)
        self.steady_guard = SteadyGuard(settings)
        self.excursion = ExcursionStop()
        self.setpoint_ft_s = float(setpoint_ft_s)
        """The speed asked for (a ground station's setpoint)."""
        self.reference_ft_s = float(setpoint_ft_s)
        """The speed flown to: moves to ``setpoint_ft_s`` at ``setpoint_slew_ft_s2``."""
        self.trim_setpoint_ft_s = float(setpoint_ft_s)
        """The speed K0 can hold (the trim it engaged at)."""
        self.tracking_error_ft_s = math.nan
        self.manual = False
        """MANUAL: the controller is off and the last command is held (open loop)."""
        self._u: np.ndarray | None = None
        """The last command, 5 inputs (imperial)."""
        self._engaged = False
        self._last_t: float | None = None
        self._dt = DEFAULT_STEP_S
        self._last: LastStep | None = None
        self.s = settings

    @property
    def s(self) -> ControlSettings:
        """The settings in force (setting them hands them to every part; see
        :meth:`reconfigure` for the checked way)."""
        return self._s

    @s.setter
    def s(self, settings: ControlSettings) -> None:
        self._s = self.run.s = self.z.s = self.steady_guard.s = self.gains.s = settings
        self._limits = (np.array(settings.u_lower, float), np.array(settings.u_upper, float))

    # -- what the service and the MAVLink side read ----------------------------------------
    @property
    def gain(self) -> GainHolder:
        """The gain in use outside BASELINE (``gain.K``)."""
        return self.gains.holder

    @property
    def gain_source(self) -> str:
        """Where the gain in use came from: ``gains.GAIN_FACTORY``, ``_K0`` or ``_LEARNED``."""
        return self.gains.source

    @property
    def K0(self) -> np.ndarray:
        return self.gains.K0

    @property
    def gain_updates(self) -> int:
        return self.gains.updates

    @property
    def episode(self):
        """The current or last learning episode."""
        return self.run.episode

    @property
    def last_result(self) -> LearningResult | None:
        return self.run.last_result

    @property
    def episodes(self) -> int:
        """Learning runs started."""
        return self.run.runs

    @property
    def stages(self) -> int:
        return self.run.stages

    @property
    def run_applied(self) -> bool:
        """Whether the current (or last) learning run applied a gain in any stage."""
        return self.run.applied

    @property
    def learning_progress(self) -> float:
        """0..1 over the whole run (all stages)."""
        return self.run.progress

    def drain_events(self) -> list[str]:
        """The events since the last drain (the list stays the one the parts append to)."""
        events = self.events[:]
        self.events.clear()
        return events

    def gain_in_use(self) -> np.ndarray:
        """The gain flying now (``GainBook.in_use``)."""
        return self.gains.in_use(self.modes.mode)

    def wants_bursts(self) -> bool:
        """Whether the steps need the plant's ``SensorBurst`` (the sub-samples of a step).

        The z sources' filters are stepped through every sub-sample all the time; Algorithm 1
        on full state uses them only for a learning run's integrals (idle flight needs the
        step's end only, which ``Sensors`` carries). The service subscribes accordingly, and
        the plant publishes bursts only while somebody subscribes: half the per-step messages
        of an idle vehicle (issue 13).
        """
        return self.z.uses_filters or self.modes.mode is AutopilotMode.LEARNING

    def steady(self) -> tuple[bool, str]:
        """Whether a learning run may start now, and if not why (``autopilot.guards``)."""
        if self.z.hold_filter_starting():
            # the law changes when the filter takes over; the steady window restarts then,
            # so steady means steady under the filter's law
            return False, "the hold filter is starting"
        return self.steady_guard.verdict(self.s)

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
        self.steady_guard.reset()
        return Outcome.ok()

    def start_learning(self) -> Outcome:
        """Start a learning run (``autopilot.learning_run``)."""
        if self.manual:
            return Outcome.denied("MANUAL: switch to GUIDED before learning")
        refusal = self.run.refusal()
        if refusal is not None:
            return Outcome.denied(refusal)
        ok, why = self.steady()
        outcome = self.modes.request_learning(ok, why)
        if outcome.accepted:
            failed = self.run.start(self._dt, self._last_t or 0.0)
            if failed is not None:
                return Outcome.denied(failed)
            self._episode_started()
        return outcome

    def stop_learning(self) -> Outcome:
        if self.run.episode is None or not self.run.learning:
            return Outcome.denied("no learning episode is running")
        self.run.abort("stopped by request", "learning stopped; " + (
            "gain of the last accepted stage kept" if self.run.applied else "previous gain kept"))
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
        or if they change the algorithm's gain size."""
        if self.modes.mode is AutopilotMode.LEARNING:
            return Outcome.denied("learning in progress: settings apply after it")
        if settings.n_z() != self.s.n_z():
            return Outcome.denied("changing the algorithm needs a restart")
        self.gains.reconfigure(settings)
        self.s = settings
        return Outcome.ok()

    # -- learning hand-off --------------------------------------------------------------
    def pending_solve(self) -> SolveJob | None:
        """The solver's job once the episode's data are complete, else None."""
        return self.run.pending_job(self.gain_in_use(), self.z)

    def judge(self, result: LearningResult) -> LearningResult:
        """The verdict on a solver's result (``LearningRun.judge``, once per result)."""
        return self.run.judge(result)

    def finish_learning(self, result: LearningResult) -> bool:
        """Apply an accepted result (after :meth:`judge`); keep the gain in use otherwise.
        Returns whether it was applied (``LearningRun.finish``)."""
        if not self.run.takes_result():
            # stopped, aborted or failsafe while solving: the result is discarded
            self.events.append("learning result discarded: the episode had ended")
            return False
        verdict = self.run.judge(result)
        if verdict.accepted:  # a rejected episode's data may be mostly transient
            self.steady_guard.learn_response(self.s.run_excitation_rms)
        return self.run.finish(verdict, self._last_t or 0.0)

    def abort_learning(self, reason: str) -> None:
        """End a run that cannot finish (a solver error): rejected with ``reason``."""
        if self.run.learning:
            self.run.abort(reason, f"learning rejected: {reason}")

    def sensors_lost(self) -> None:
        self.modes.sensors_lost()
        if self.run.exciting:
            self.run.abort("sensors lost", "learning aborted: sensors lost")
        self.gains.fly_k0(False)
        self._engaged = False

    # -- the control step ---------------------------------------------------------------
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
        if self._last_t is not None and 0 < m.t_s - self._last_t < 1.0:
            self._dt = m.t_s - self._last_t
        self.modes.sensors_ok()
        if not self._engaged:
            self._engage(m)
        h = self._dt
        self._move_reference(h)
        e = m.x[0] - self.reference_ft_s
        self.tracking_error_ft_s = m.x[0] - self.setpoint_ft_s
        # 1. z: the data's panels and the law's z
        zs = self.z.step(m, burst, self.reference_ft_s, h, self._last, self.run.exciting)
        if self.z.hold_took_over:
            self.steady_guard.reset()  # what was steady under the measured z proves nothing
        # 2. the learning run: the next stage when due, this step's data, the excursion stop
        if self.run.maybe_next_stage(h, m.t_s):
            self._episode_started()
        if self.run.exciting:
            self.run.record(m, burst, zs, self._last)
        exploring = self.run.exciting  # recording the window's last step ends the excitation
        smooth = self.excursion.observe(m, h, exploring)
        if exploring:
            why = self.excursion.check(self.s, smooth, m.full_state, h)
            if why is not None:
                self.run.abort(f"excitation stopped: {why}",
                               f"learning rejected: excitation stopped: {why}")
                exploring = False
        # 3. the law
        v = -self.gain_in_use() @ zs.z
        w = self.run.exploration(m) if exploring else None
        if w is not None:
            v = v + w
        exploring = w is not None
        self._u[U_P], _ = integrate_rate(self._u[U_P], v, h, *self._limits)
        # 4. steadiness, and what the next step needs of this one
        self.steady_guard.add(self.steady_guard.signals(m, zs.Z[-1], e), h, exploring)
        self._last_t = m.t_s
        self._last = LastStep(m.step, zs.Z[-1], exploring, m.u[U_P].copy())
        return self._u.copy()

    def _engage(self, m: Measurement) -> None:
        """Bumpless: start from the measured actuator positions, every filter at rest."""
        self._u = m.u.copy()
        self._engaged = True
        self._last = None
        self.excursion.restart()
        if self.s.setpoint_slew_ft_s2 > 0 and math.isfinite(m.x[0]):
            self.reference_ft_s = float(m.x[0])  # and ramp from the speed flown
        self.z.engage(m)

    def _episode_started(self) -> None:
        self.steady_guard.episode_started()
        self.excursion.episode_started()

    def _move_reference(self, h: float) -> None:
        gap = self.setpoint_ft_s - self.reference_ft_s
        slew = self.s.setpoint_slew_ft_s2
        if gap == 0.0:
            return
        if not slew > 0 or abs(gap) <= slew * h:
            self.reference_ft_s = self.setpoint_ft_s
        else:
            self.reference_ft_s += math.copysign(slew * h, gap)

