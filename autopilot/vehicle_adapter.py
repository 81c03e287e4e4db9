"""The autopilot service seen through the MAVLink endpoint's ``VehicleControl`` protocol.

Translates between the endpoint's vocabulary (SI, ArduPlane-style MANUAL / GUIDED /
AUTOTUNE) and the core's (imperial, the mode machine of ``autopilot.modes``), and
mirrors learning progress and results into the read-only parameters
(``IRL_STATUS``, ``IRL_K*``, ``IRL_ITERS``, ``IRL_ERR``) so every GCS cache updates.
All calls take the service lock: the endpoint calls from its own thread.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.gains import state_feedback_view
from autopilot.mavlink.vehicle import (
    ControlSurfaces,
    Mode,
    Outcome,
    VehicleSnapshot,
)
from autopilot.parameters import (
    N_AUG_STATES,
    N_INPUTS,
    LearningStatus,
    ParameterStore,
    gain_name,
)
from autopilot.service import AutopilotService
from hfa_bus import AutopilotMode
from hfa_bus import LearningPhase as BusPhase
from hfa_bus.units import FT_TO_M, M_TO_FT

_PHASE = {BusPhase.IDLE: LearningStatus.IDLE, BusPhase.STEADY_CHECK: LearningStatus.WAITING_STEADY,
          BusPhase.EXCITATION: LearningStatus.EXCITING, BusPhase.SOLVING: LearningStatus.SOLVING,
          BusPhase.APPLIED: LearningStatus.APPLIED, BusPhase.REJECTED: LearningStatus.REJECTED}
MAX_THRUST_LBF = 2000.0


def _wrap(angle_rad: float) -> float:
    """Angle in [-pi, pi) (MAVLink attitude convention)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def _run_phase(core) -> LearningStatus:
    """The phase of the learning RUN (stages included) as the endpoint expects it.

    Between stages the episode has ended but the run goes on: shown as WAITING_STEADY
    (settling under the new gain). After the run: APPLIED if any stage applied a gain.
    """
    ep = core.episode
    if ep is None:
        return LearningStatus.IDLE
    if core.modes.mode is AutopilotMode.LEARNING:
        if ep.phase in (BusPhase.APPLIED, BusPhase.REJECTED):
            return LearningStatus.WAITING_STEADY
        return _PHASE[ep.phase]
    if core.run_applied:
        return LearningStatus.APPLIED
    return _PHASE[ep.phase] if ep.phase is not BusPhase.EXCITATION else LearningStatus.REJECTED


class AutopilotVehicle:
    """``VehicleControl`` over an ``AutopilotService`` (thread-safe through its lock)."""

    def __init__(self, service: AutopilotService, params: ParameterStore) -> None:
        self.service = service
        self.params = params
        self._published: tuple | None = None
        service.tick_hooks.append(self.publish_learning_parameters)

    # -- VehicleControl ---------------------------------------------------------------
    def snapshot(self) -> VehicleSnapshot:
        svc = self.service
        with svc.lock:
            core = svc.core
            m = svc.last_measurement
            ep = core.episode
            mode = core.modes.mode
            phase = _run_phase(core)
            result = core.last_result
            text = ""
            if ep is not None and ep.phase is BusPhase.REJECTED:
                text = f"rejected: {ep.reason}"
            elif result is not None and result.accepted:
                text = f"applied: {result.iterations} iterations, rank {result.rank}"
            snap = dict(
                time_boot_ms=int((svc.clock() - svc.started_wall) * 1000),
                airspeed_setpoint_m_s=core.setpoint_ft_s * FT_TO_M,
                mode=(Mode.MANUAL if core.manual else Mode.AUTOTUNE
                      if mode is AutopilotMode.LEARNING else Mode.GUIDED),
                plant_connected=mode not in (AutopilotMode.NO_PLANT, AutopilotMode.FAILSAFE),
                failsafe=mode is AutopilotMode.FAILSAFE,
                learning_phase=phase,
                learning_progress=core.learning_progress,
                learning_episode=core.episodes,
                learning_result_text=text,
                learned_gain_present=core.modes.has_learned_gain,
            )
            if m is not None:
                x, xd, u = m.x, m.x_dot, m.u
                snap.update(
                    airspeed_m_s=x[0] * FT_TO_M,
                    tracking_error_m_s=(core.setpoint_ft_s - x[0]) * FT_TO_M,
                    altitude_m=x[2] * FT_TO_M if math.isfinite(x[2]) else 12192.0,
                    climb_rate_m_s=xd[2] * FT_TO_M if math.isfinite(xd[2]) else 0.0,
                    pitch_rad=_wrap(x[3]) if math.isfinite(x[3]) else 0.0,
                    pitch_rate_rad_s=x[4] if math.isfinite(x[4]) else 0.0,
                    alpha_rad=x[1] if math.isfinite(x[1]) else 0.0,
                    dihedral_rad=x[5] if math.isfinite(x[5]) else 0.0,
                    throttle_fraction=min(1.0, max(0.0, u[0] / MAX_THRUST_LBF)),
                    surfaces=ControlSurfaces(float(u[1]), float(u[2]), float(u[3]),
                                             float(u[4])),
                )
        return VehicleSnapshot(**snap)

    def set_airspeed_setpoint(self, airspeed_m_s: float) -> Outcome:
        try:
            v = float(airspeed_m_s)
        except (TypeError, ValueError):
            return Outcome.denied("setpoint is not a number")
        with self.service.lock:
            return self.service.core.set_setpoint(v * M_TO_FT)

    def set_mode(self, mode: Mode) -> Outcome:
        with self.service.lock:
            core = self.service.core
            if mode is Mode.MANUAL:
                return core.request_manual()
            if mode is Mode.GUIDED:
                if core.modes.mode is AutopilotMode.LEARNING:
                    return Outcome.denied("learning in progress: stop it first")
                if core.manual or core.modes.mode is AutopilotMode.BASELINE:
                    return core.request_hold()
                return Outcome.ok()
            if mode is Mode.AUTOTUNE:
                if core.modes.mode is AutopilotMode.LEARNING:
                    return Outcome.ok()  # idempotent: already learning
                return self.start_learning()
        return Outcome.denied(f"mode {mode} not supported")

    def start_learning(self) -> Outcome:
        with self.service.lock:
            if self.service.core.modes.mode is AutopilotMode.LEARNING:
                return Outcome.busy("a learning episode is already running")
        return self.service.start_learning()

    def stop_learning(self) -> Outcome:
        with self.service.lock:
            return self.service.core.stop_learning()

    # -- parameters mirror --------------------------------------------------------------
    def publish_learning_parameters(self) -> None:
        """Write IRL_STATUS and, after a learned gain, IRL_K*/IRL_ITERS/IRL_ERR (on change)."""
        with self.service.lock:
            core = self.service.core
            phase = _run_phase(core)
            result = core.last_result
            K = state_feedback_view(core.s, core.gain.K) if core.modes.has_learned_gain else None
        key = (phase, id(result), core.gain_updates)
        if key == self._published:
            return
        self._published = key
        values: dict[str, float] = {"IRL_STATUS": int(phase)}
        if result is not None:
            values["IRL_ITERS"] = int(result.iterations)
            if math.isfinite(result.residual):
                values["IRL_ERR"] = float(result.residual)
        if K is not None and K.shape == (N_INPUTS, N_AUG_STATES) and np.all(np.isfinite(K)):
            values.update({gain_name(i, j): float(K[i, j]) for i in range(N_INPUTS)
                           for j in range(N_AUG_STATES)})
            values["IRL_K_VALID"] = 1
        self.params.set_many_internal(values)


