"""The plant as a pure state machine: simulator + sensors + command handling.

No clock, no bus: the service (``plant_sim.service``) decides when to call
``advance`` (lockstep or real time) and carries the messages. Everything the
plant publishes is built here, through ``plant_sim.boundary`` (the only place
units are converted).

Sensor errors (``plant_sim.sensors``: a named set, ``ideal`` by default; seeded) are
applied to every measured sample, Sensors and SensorBurst alike; the ground truth stays
exact. A diverged simulation (non-finite state, e.g. the
aircraft left the atmosphere table) is reset to the trim and counted rather
than raised: the loop never throws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hfa_bus import (
    ActuatorCommand,
    GroundTruth,
    MeasurementMode,
    PlantModel,
    PlantStatus,
    SensorBurst,
    Sensors,
    SyncMode,
    WatchdogState,
)
from hfa_bus.messages import ACTUATOR_WATCHDOG_S, DEFAULT_LOCKSTEP_TIMEOUT_S, NO_DERIVATIVE_SHIFT
from plant_sim.boundary import (
    burst_message,
    burst_payload,
    command_to_imperial,
    ground_truth_message,
    ground_truth_payload,
    sensors_message,
    sensors_payload,
)
from plant_sim.linearize import design_model
from plant_sim.params import DEFAULT_PARAMS, Variant
from plant_sim.sensors import SensorModel, SensorSet, custom_noise_set, sensor_set
from plant_sim.simulate import DEFAULT_PHYSICS_STEP_S, LinearPlant, NonlinearPlant
from plant_sim.trim import check_eta, trim_at


@dataclass(frozen=True)
class PlantConfig:
    """Configuration of the plant service, validated once at start-up."""

    vehicle: str = "vfa1"
    sync: SyncMode = SyncMode.LOCKSTEP
    model: PlantModel = PlantModel.NONLINEAR
    measurement: MeasurementMode = MeasurementMode.FULL_STATE
    variant: Variant = Variant.SIM_VFA
    eta0_rad: float = math.radians(5.0)
    sensor_period_s: float = 0.01
    physics_step_s: float = DEFAULT_PHYSICS_STEP_S
    speed_factor: float = 1.0
    lockstep_timeout_s: float = DEFAULT_LOCKSTEP_TIMEOUT_S
    watchdog_s: float = ACTUATOR_WATCHDOG_S
    noise_airspeed_m_s: float = 0.0
    noise_angle_rad: float = 0.0
    noise_rate_rad_s: float = 0.0
    seed: int = 0
    sensor_set: str = "ideal"
    """Named sensor set (``plant_sim.sensors``): ``ideal`` or ``typical``."""
    sensor_scale: float = 1.0
    """Multiplies every std and bias of the sensor set (1/100 of typical: 0.01)."""
    eta_rate_rad_s: float = math.radians(0.2)
    """How fast an in-flight trim move (``move_trim``) shifts the airframe's trim."""

    def __post_init__(self) -> None:
        check_eta(self.eta0_rad)
        for name in ("sensor_period_s", "physics_step_s", "speed_factor", "lockstep_timeout_s",
                     "watchdog_s", "eta_rate_rad_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive and finite, got {v}")
        for name in ("noise_airspeed_m_s", "noise_angle_rad", "noise_rate_rad_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be >= 0 and finite, got {v}")
        self.sensors()  # an unknown set or a bad scale: ValueError now, not in flight
        ratio = self.sensor_period_s / self.physics_step_s
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(f"sensor period {self.sensor_period_s} s must be a whole multiple "
                             f"of the physics step {self.physics_step_s} s")
        if not 0.001 <= self.sensor_period_s <= 0.1:
            raise ValueError(f"sensor period must be in [0.001, 0.1] s, got "
                             f"{self.sensor_period_s}")
        if not 1e-3 <= self.speed_factor <= 1e3:
            raise ValueError(f"speed factor must be in [0.001, 1000], got {self.speed_factor}")

    @property
    def sensor_period_ns(self) -> int:
        return round(self.sensor_period_s * 1e9)

    def sensors(self) -> SensorSet:
        """The sensor set this configuration names (the older ``noise_*`` options, if
        any is set, make a custom set with those stds)."""
        if self.noise_airspeed_m_s or self.noise_angle_rad or self.noise_rate_rad_s:
            return custom_noise_set(self.noise_airspeed_m_s, self.noise_angle_rad,
                                    self.noise_rate_rad_s)
        return sensor_set(self.sensor_set, self.sensor_scale)


ENVELOPE = {  # state index: (name, low, high), imperial
    0: ("airspeed", 20.0, 300.0),
    1: ("alpha", -0.5, 0.5),
    3: ("pitch", -1.2, 1.2),
    5: ("dihedral", -0.9, 1.2),
}
"""Where the model stops describing flight (stall, loop, folded wing)."""


def envelope_violation(x) -> str:
    """Why state ``x`` is outside the flight envelope, or '' if it is inside."""
    for i, (name, lo, hi) in ENVELOPE.items():
        if not lo <= x[i] <= hi:
            return f"{name} {x[i]:.3g} outside [{lo:g}, {hi:g}]"
    return ""


OFFSET_INPUTS = (0, 1, 4)
"""The inputs an in-flight trim move shifts: thrust, centre aileron, outer elevator (the
channels the velocity hold does not fly; it finds delta_ao and delta_ec itself)."""


class PlantCore:
    """Simulator, measurement and command state of one plant (pure).

    In-flight trim moves (``move_trim``, ``SimControl`` ``SET_ETA``): the VFA's trim
    dihedral is set by the inputs. At V = 68 ft/s and 40,000 ft each eta0 has its own
    trim thrust and outer elevator (sim-vfa's trim procedure), so a move to eta0' shifts
    thrust, centre aileron and outer elevator by the difference of the two trims, ramped
    at ``eta_rate_rad_s``: the airframe's configuration changes (as a payload or fuel
    shift would) and the closed loop settles at the new trim. The shift is the
    airframe's, not the autopilot's: it is added to what is commanded, and ``Sensors``
    reports the actuators in the command frame (without it), so a velocity-form
    autopilot engages bumplessly at any time; ``GroundTruth`` has the physical inputs.
    """

    def __init__(self, config: PlantConfig) -> None:
        self.config = config
        self.params = DEFAULT_PARAMS.with_variant(config.variant)
        self.set_sensors(config.sensors())
        self.commands_applied = 0
        self.commands_dropped = 0
        """Payloads rejected by the decoder plus non-finite commands (set by the service)."""
        self.rejected_nonfinite = 0
        self.commands_late = 0
        self.command_timeouts = 0
        self.resets_on_divergence = 0
        self.last_departure = ""
        self.paused = False
        self.speed_factor = config.speed_factor
        self.reset(config.eta0_rad)

    # -- lifecycle -----------------------------------------------------------------------
    def reset(self, eta_rad: float) -> None:
        """Restart at the trim for ``eta_rad``: step 0, time 0, no command yet."""
        eta = check_eta(eta_rad)
        self.trim = trim_at(eta, self.params)
        self.reset_trim = self.trim
        """The trim the simulation was reset at (reference of the input shift)."""
        self._u_offset = np.zeros(5)
        self._offset_from = np.zeros(5)
        self._offset_to = np.zeros(5)
        self._move_s = 1.0  # progress 0..1 of the current trim move (1: none)
        self._move_rate = 0.0
        self._eta_from = eta
        self._u_cmd: np.ndarray | None = None
        self._offset_rate: np.ndarray | None = None
        if self.config.model is PlantModel.LINEAR:
            dm = design_model(eta, self.params, trim=self.trim)
            self.sim = LinearPlant.from_design(dm, self.params, self.config.physics_step_s,
                                               self.config.sensor_period_s)
        else:
            # Commands are ramped over the command period (first-order hold; see actuators).
            self.sim = NonlinearPlant(self.trim.x, self.trim.u, self.params,
                                      self.config.physics_step_s, self.config.sensor_period_s)
        self.sim.record_substeps = True  # for the SensorBurst of every period
        if hasattr(self, "sensor_model"):
            self.sensor_model.reset()
            self._measured_step = -1
        self.eta0_rad = eta
        self.step = 0
        self.watchdog = WatchdogState.NO_COMMAND_YET

    @property
    def time_ns(self) -> int:
        return self.step * self.config.sensor_period_ns

    # -- commands ------------------------------------------------------------------------
    def apply_command(self, cmd: ActuatorCommand) -> bool:
        """Apply a command answering the current step; older steps are counted late.

        Non-finite commands are refused (counted as dropped); the previous command holds.
        """
        return self.apply_command_imperial(cmd.step, command_to_imperial(cmd))

    def apply_command_imperial(self, step: int, u) -> bool:
        """``apply_command`` for a command already converted to imperial ``u``."""
        if step < self.step:
            self.commands_late += 1
            return False
        u = np.asarray(u, float)
        if not self.sim.set_command(u + self._u_offset):
            self.rejected_nonfinite += 1
            return False
        self._u_cmd = u.copy()
        self.commands_applied += 1
        self.watchdog = WatchdogState.COMMANDED
        return True

    def hold_trim(self) -> None:
        """Command the trim actuators (real-time watchdog): the physical inputs of the
        current trim (the target of a trim move)."""
        self.sim.set_command(self.trim.u)
        self._u_cmd = None
        self.watchdog = WatchdogState.HOLDING_TRIM

    # -- in-flight trim moves ------------------------------------------------------------
    @property
    def eta_now_rad(self) -> float:
        """The trim dihedral the airframe is configured for now (moves during a trim move)."""
        return self._eta_from + self._move_s * (self.eta0_rad - self._eta_from)

    @property
    def moving_trim(self) -> bool:
        return self._move_s < 1.0

    def move_trim(self, eta_rad: float) -> float:
        """Start moving the airframe's trim to dihedral ``eta_rad`` (class docstring).

        Returns the duration of the move in seconds. Raises ``ValueError`` (nothing
        changed) for a dihedral without a trim or on the linear plant, which has one
        operating point (reset it to another trim instead).
        """
        if self.config.model is PlantModel.LINEAR:
            raise ValueError("the linear plant has one operating point: reset it to a trim "
                             "at the new dihedral instead")
        eta = check_eta(eta_rad)
        target = trim_at(eta, self.params)
        now = self.eta_now_rad
        self._offset_from = self._u_offset.copy()
        self._offset_to = np.zeros(5)
        idx = list(OFFSET_INPUTS)
        self._offset_to[idx] = target.u[idx] - self.reset_trim.u[idx]
        self._eta_from = now
        self.eta0_rad = eta
        self.trim = target
        duration = abs(eta - now) / self.config.eta_rate_rad_s
        if duration < self.config.sensor_period_s:
            self._move_s = 1.0
            self._set_offset(self._offset_to)
            return 0.0
        self._move_s = 0.0
        self._move_rate = self.config.sensor_period_s / duration
        return duration

    def _set_offset(self, offset: np.ndarray) -> None:
        self._u_offset = offset
        if self._u_cmd is not None:
            self.sim.set_command(self._u_cmd + offset)

    def _advance_trim_move(self) -> None:
        if self._move_s >= 1.0:
            self._offset_rate = None
            return
        before = self._move_s
        self._move_s = min(1.0, self._move_s + self._move_rate)
        self._offset_rate = ((self._move_s - before) / self.config.sensor_period_s
                             * (self._offset_to - self._offset_from))
        self._set_offset(self._offset_from + self._move_s * (self._offset_to - self._offset_from))

    def note_timeout(self) -> None:
        """Lockstep: the command for this step did not come; the last one holds."""
        self.command_timeouts += 1
        if self.watchdog is not WatchdogState.NO_COMMAND_YET:
            self.watchdog = WatchdogState.HOLDING_LAST

    # -- time ----------------------------------------------------------------------------
    def advance(self) -> None:
        """One sensor period of simulation.

        A state that leaves the flight envelope (or becomes non-finite) is a
        departure: the plant resets to its trim, counts it and says why, so the
        simulation never integrates a meaningless state (a SITL "crash").
        """
        self._advance_trim_move()
        try:
            self.sim.advance(self.config.sensor_period_s)
            why = envelope_violation(self.sim.x)
        except FloatingPointError as exc:
            why = str(exc)
        if why:
            self.resets_on_divergence += 1
            self.last_departure = f"departed at t = {self.time_ns * 1e-9:.2f} s: {why}"
            step = self.step
            self.reset(self.eta0_rad)  # at the target of a trim move, if one was running
            self.step = step
        self.step += 1

    # -- sensors -------------------------------------------------------------------------
    def set_sensors(self, sset: SensorSet) -> None:
        """Fly on another sensor set from now on (``SimSensors``; seeded as configured)."""
        self.sensor_model = SensorModel(sset, self.config.seed)
        self._no_derivative = sum(1 << (NO_DERIVATIVE_SHIFT + i)
                                  for i in sset.missing_derivatives())
        self._measured_rows: np.ndarray | None = None
        self._measured_step = -1

    def _measure(self) -> np.ndarray:
        """The measured rows [x, x_dot] of this step: the physics sub-samples of the period
        that just ended (at step 0 the state itself), through the sensor model once."""
        if self._measured_step != self.step:
            sub = self.sim.substeps
            rows = (sub if len(sub) else
                    np.concatenate([self.sim.x, self.sim.x_dot])[None, :])
            self._measured_rows = self.sensor_model.apply(rows, self.config.physics_step_s)
            self._measured_step = self.step
        return self._measured_rows

    # -- outputs -------------------------------------------------------------------------
    def _measured(self) -> tuple:
        if self.sensor_model.ideal:
            x, x_dot = self.sim.x, self.sim.x_dot
        else:  # the Sensors sample is the last sub-sample's reading: one sensor, one reading
            last = self._measure()[-1]
            x, x_dot = last[:7], last[7:]
        # actuators in the command frame: the airframe's trim-move shift is not the autopilot's
        rate = self.sim.u_rate
        if self._offset_rate is not None:
            rate = rate - self._offset_rate
        return (self.step, self.time_ns, self.config.measurement, x, x_dot,
                self.sim.u - self._u_offset, rate, self._no_derivative)

    def sensors(self) -> Sensors:
        """The measured signals of the current step (through the sensor set)."""
        return sensors_message(*self._measured())

    def sensors_payload(self) -> bytes:
        """``encode(self.sensors())`` without the message object (the service's path)."""
        return sensors_payload(*self._measured())

    def _substeps(self) -> tuple:
        c = self.config
        sub = self.sim.substeps
        if len(sub) and not self.sensor_model.ideal:
            sub = self._measure()
        return self.step, self.time_ns, c.measurement, sub, round(c.physics_step_s * 1e9)

    def burst(self) -> SensorBurst:
        """The physics sub-samples of the period that ended at this step (none at step 0),
        through the sensor model (the last one is the ``Sensors`` sample)."""
        return burst_message(*self._substeps())

    def burst_payload(self) -> bytes:
        """``encode(self.burst())`` without the message object (the service's path)."""
        return burst_payload(*self._substeps())

    def ground_truth(self) -> GroundTruth:
        return ground_truth_message(self.step, self.time_ns, self.sim.x, self.sim.x_dot,
                                    self.sim.u)

    def ground_truth_payload(self) -> bytes:
        return ground_truth_payload(self.step, self.time_ns, self.sim.x, self.sim.x_dot,
                                    self.sim.u)

    def status(self) -> PlantStatus:
        c = self.config
        return PlantStatus(self.step, self.time_ns, c.sync, c.model, self.watchdog,
                           int(self.paused), self.eta_now_rad, self.speed_factor,
                           c.sensor_period_ns, self.commands_applied, self.commands_dropped,
                           self.commands_late, self.command_timeouts)


def warm_up_compiled(config: PlantConfig) -> None:
    """Run every compiled (numba) path of a plant step once, on a throwaway core, so that
    the first real-time periods do not pay for compiling them: sensors, a command, a step
    and a burst cost 2.9 s on their first call without numba's cache (0.25 + 0.6 + 1.8 +
    0.26 s measured here; 20 ms with it), and a real-time plant stalled that long on its
    first command. The caller's core, its noise draws and counters are not touched."""
    core = PlantCore(config)
    core.sensors_payload()
    core.apply_command_imperial(core.step, core.trim.u)
    core.advance()
    core.burst_payload()
