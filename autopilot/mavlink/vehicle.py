"""The interface between the MAVLink endpoint and the autopilot core, and a fake vehicle.

The endpoint reads the vehicle only through :meth:`VehicleControl.snapshot` (a frozen
:class:`VehicleSnapshot` in SI units) and changes it only through the four ``VehicleControl``
methods, each returning an :class:`Outcome`. The autopilot service implements the protocol; the
endpoint calls it from the server's thread, so an implementation must be thread-safe
(:class:`ThreadSafeVehicle` wraps any implementation with a lock).

:class:`FakeVehicle` is a pure, scriptable stand-in for tests and the demo: airspeed follows the
setpoint with a first-order lag ``V' = (V_sp - V) / tau`` when :meth:`FakeVehicle.step` is
called with ``dt``; a learning run walks through the phases in a few seconds and then applies a
fixed gain.
"""

from __future__ import annotations

import enum
import math
import threading
from dataclasses import dataclass, replace
from typing import Protocol, runtime_checkable

from autopilot.outcome import Outcome, Result  # noqa: F401 - part of this module's API
from autopilot.parameters import (
    N_AUG_STATES,
    N_INPUTS,
    TRIM_AIRSPEED_M_S,
    LearningStatus,
    ParameterStore,
    gain_name,
)


class Mode(enum.Enum):
    """Autopilot modes: MANUAL (controller off), GUIDED (velocity hold), AUTOTUNE (learning)."""

    MANUAL = "manual"
    GUIDED = "guided"
    AUTOTUNE = "autotune"


@dataclass(frozen=True)
class ControlSurfaces:
    """Control-surface deflections (rad) and total thrust fraction."""

    aileron_center_rad: float = 0.0
    aileron_outer_rad: float = 0.0
    elevator_center_rad: float = 0.0
    elevator_outer_rad: float = 0.0


@dataclass(frozen=True)
class VehicleSnapshot:
    """Everything the endpoint shows, in SI units; frozen, so it can cross threads.

    ``time_boot_ms`` is the autopilot's time since start (simulated or wall, the core decides).
    ``heading_rad`` is the course over ground from north (the longitudinal model flies
    straight; the endpoint integrates position from airspeed and heading).
    ``learning_episode`` counts started learning runs: the core increments it when a run starts
    (the long-running learn command waits for the run with the new number to end).
    """

    time_boot_ms: int = 0
    airspeed_m_s: float = TRIM_AIRSPEED_M_S
    airspeed_setpoint_m_s: float = TRIM_AIRSPEED_M_S
    tracking_error_m_s: float = 0.0
    altitude_m: float = 12192.0  # the VFA trim altitude, 40,000 ft
    climb_rate_m_s: float = 0.0
    pitch_rad: float = math.radians(2.8)
    pitch_rate_rad_s: float = 0.0
    alpha_rad: float = math.radians(2.8)
    dihedral_rad: float = math.radians(5.0)
    heading_rad: float = 0.0
    throttle_fraction: float = 0.3
    surfaces: ControlSurfaces = ControlSurfaces()
    mode: Mode = Mode.GUIDED
    plant_connected: bool = True
    failsafe: bool = False
    learning_phase: LearningStatus = LearningStatus.IDLE
    learning_progress: float = 0.0
    learning_episode: int = 0
    learning_result_text: str = ""
    learned_gain_present: bool = False


@runtime_checkable
class VehicleControl(Protocol):
    """What the MAVLink endpoint needs from the autopilot core. All methods must not raise."""

    def snapshot(self) -> VehicleSnapshot: ...

    def set_airspeed_setpoint(self, airspeed_m_s: float) -> Outcome: ...

    def set_mode(self, mode: Mode) -> Outcome: ...

    def start_learning(self) -> Outcome: ...

    def stop_learning(self) -> Outcome: ...


class ThreadSafeVehicle:
    """Wrap a VehicleControl (plus its ``step``) so every call holds one lock."""

    def __init__(self, vehicle, lock: threading.Lock | None = None):
        self._v = vehicle
        self._lock = lock or threading.Lock()

    def snapshot(self) -> VehicleSnapshot:
        with self._lock:
            return self._v.snapshot()

    def set_airspeed_setpoint(self, airspeed_m_s: float) -> Outcome:
        with self._lock:
            return self._v.set_airspeed_setpoint(airspeed_m_s)

    def set_mode(self, mode: Mode) -> Outcome:
        with self._lock:
            return self._v.set_mode(mode)

    def start_learning(self) -> Outcome:
        with self._lock:
            return self._v.start_learning()

    def stop_learning(self) -> Outcome:
        with self._lock:
            return self._v.stop_learning()

    def step(self, dt_s: float) -> None:
        with self._lock:
            self._v.step(dt_s)


# Fake learning schedule: seconds spent in each active phase.
FAKE_PHASE_S = ((LearningStatus.WAITING_STEADY, 0.5), (LearningStatus.EXCITING, 2.0),
                (LearningStatus.SOLVING, 0.5))
FAKE_GAIN = tuple(tuple(0.01 * (i + 1) * (j + 1) for j in range(N_AUG_STATES))
                  for i in range(N_INPUTS))


class FakeVehicle:
    """Pure, scriptable vehicle: first-order airspeed, scripted learning runs.

    Parameters
    ----------
    params : ParameterStore or None
        Airspeed bounds (AS_MIN/AS_MAX) come from here, and a finished run writes the learned
        gain and learning status into it (as the real core does). None: 15..30 m/s, no writes.
    tau_s : float
        Airspeed time constant of the first-order lag.
    learning_outcome : Result
        ACCEPTED makes runs end APPLIED; anything else makes them end REJECTED.
    """

    def __init__(self, params: ParameterStore | None = None, tau_s: float = 1.0,
                 learning_outcome: Result = Result.ACCEPTED):
        self.params = params
        self.tau_s = tau_s
        self.learning_outcome = learning_outcome
        self._s = VehicleSnapshot()
        self._t_s = 0.0
        self._learn_t_s = 0.0
        self._mode_before_learning = Mode.GUIDED
        self.calls: list[tuple[str, object]] = []  # for tests: every control request seen

    def snapshot(self) -> VehicleSnapshot:
        return self._s

    def _bounds(self) -> tuple[float, float]:
        if self.params is None:
            return 15.0, 30.0
        return float(self.params.get("AS_MIN")), float(self.params.get("AS_MAX"))

    def set_airspeed_setpoint(self, airspeed_m_s: float) -> Outcome:
        self.calls.append(("setpoint", airspeed_m_s))
        lo, hi = self._bounds()
        if not math.isfinite(airspeed_m_s) or not lo <= airspeed_m_s <= hi:
            return Outcome.denied(f"airspeed {airspeed_m_s} outside {lo:g}..{hi:g} m/s")
        self._s = replace(self._s, airspeed_setpoint_m_s=float(airspeed_m_s))
        return Outcome.ok()

    def set_mode(self, mode: Mode) -> Outcome:
        self.calls.append(("mode", mode))
        if mode is Mode.AUTOTUNE:
            return self.start_learning()
        if self._s.learning_phase.active:
            self.stop_learning()
        self._s = replace(self._s, mode=mode)
        return Outcome.ok()

    def start_learning(self) -> Outcome:
        self.calls.append(("start_learning", None))
        if self._s.learning_phase.active:
            return Outcome.ok("already learning")
        if not self._s.plant_connected:
            return Outcome.busy("plant not connected")
        if self._s.mode is not Mode.AUTOTUNE:
            self._mode_before_learning = self._s.mode
        self._learn_t_s = 0.0
        self._s = replace(self._s, mode=Mode.AUTOTUNE, learning_phase=FAKE_PHASE_S[0][0],
                          learning_progress=0.0, learning_episode=self._s.learning_episode + 1,
                          learning_result_text="")
        self._write_status()
        return Outcome.ok()

    def stop_learning(self) -> Outcome:
        self.calls.append(("stop_learning", None))
        if not self._s.learning_phase.active:
            return Outcome.ok("not learning")
        self._s = replace(self._s, mode=self._mode_before_learning,
                          learning_phase=LearningStatus.IDLE, learning_progress=0.0,
                          learning_result_text="learning stopped")
        self._write_status()
        return Outcome.ok()

    # --- scripting -----------------------------------------------------------------------
    def set_plant_connected(self, connected: bool) -> None:
        self._s = replace(self._s, plant_connected=connected)

    def step(self, dt_s: float) -> None:
        """Advance ``dt_s`` seconds: first-order airspeed, altitude, learning schedule."""
        if not (math.isfinite(dt_s) and dt_s > 0):
            return
        s = self._s
        self._t_s += dt_s
        v = s.airspeed_m_s
        if s.mode is not Mode.MANUAL:
            v += (s.airspeed_setpoint_m_s - v) * (1.0 - math.exp(-dt_s / self.tau_s))
        accel = (v - s.airspeed_m_s) / dt_s
        pitch = math.radians(2.8) + 0.02 * accel
        self._s = replace(s, time_boot_ms=int(self._t_s * 1000), airspeed_m_s=v,
                          tracking_error_m_s=s.airspeed_setpoint_m_s - v,
                          pitch_rate_rad_s=(pitch - s.pitch_rad) / dt_s, pitch_rad=pitch,
                          throttle_fraction=min(1.0, max(0.0, 0.3 + 0.05 * accel)))
        if self._s.learning_phase.active:
            self._step_learning(dt_s)

    def _step_learning(self, dt_s: float) -> None:
        self._learn_t_s += dt_s
        total = sum(d for _, d in FAKE_PHASE_S)
        elapsed = 0.0
        for phase, duration in FAKE_PHASE_S:
            elapsed += duration
            if self._learn_t_s < elapsed:
                if phase is not self._s.learning_phase:
                    self._s = replace(self._s, learning_phase=phase)
                    self._write_status()
                self._s = replace(self._s, learning_progress=self._learn_t_s / total)
                return
        applied = self.learning_outcome is Result.ACCEPTED
        self._s = replace(
            self._s,
            learning_phase=LearningStatus.APPLIED if applied else LearningStatus.REJECTED,
            learning_progress=1.0, mode=self._mode_before_learning,
            learned_gain_present=self._s.learned_gain_present or applied,
            learning_result_text="gain applied, 6 iterations" if applied
            else "gain rejected: data rank deficient")
        self._write_status(gain=FAKE_GAIN if applied else None)

    def _write_status(self, gain=None) -> None:
        if self.params is None:
            return
        values: dict[str, float] = {"IRL_STATUS": int(self._s.learning_phase)}
        if gain is not None:
            values.update({gain_name(i, j): gain[i][j] for i in range(N_INPUTS)
                           for j in range(N_AUG_STATES)})
            values.update({"IRL_K_VALID": 1, "IRL_ITERS": 6, "IRL_ERR": 1.4e-8})
        self.params.set_many_internal(values)
