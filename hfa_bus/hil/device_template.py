"""Template of a real-device bridge: put hardware on the bus in place of the simulated plant.

Copy this file, implement :class:`Device` for your hardware (serial port, CAN,
a zenoh-pico microcontroller behind a UDP socket ...), and run
``DeviceBridge(bus, BridgeConfig(vehicle=...), YourDevice()).run()``. The bridge
keeps the contract of ``docs/bus-contract.md`` (real-time rules) so that the
autopilot cannot tell it from ``python -m plant_sim run --sync realtime``:

- ``Sensors`` every sensor period on ``hfa/<vehicle>/@v1/sensors``; the header
  ``step`` counts periods from 0, ``time_ns = step * sensor_period_ns`` (device
  time, not wall time), values in SI units, ``valid_mask`` per measurement mode;
- ``PlantStatus`` about every 0.5 s and whenever the watchdog state changes;
- the liveliness token ``alive/plant`` for as long as the bridge runs;
- ``ActuatorCommand``: the latest finite command is written to the device;
  a non-finite one is rejected (previous command held, counted in
  ``commands_dropped``); with no valid command for ``ACTUATOR_WATCHDOG_S`` (0.2 s)
  after the first one the device is told to hold its safe (trim) actuators:
  ``HOLDING_TRIM`` (the time counted as :mod:`hfa_bus.watchdog` says: not a stretch in
  which the machine stopped the bridge itself).

The control law of the bridge (:class:`BridgeCore`) is pure and is unit-tested;
:class:`DeviceBridge` only adds the clock and the bus. :class:`LagDevice` is a
stand-in "hardware" (constant flight state, actuators that follow commands with a
first-order lag) so the template runs and is checked without a device::

    python -m hfa_bus.hil device --vehicle bench1 --sensor-hz 100 --connect tcp/127.0.0.1:7447
    python -m hfa_bus check --vehicle bench1 --connect tcp/127.0.0.1:7447

Check your own bridge the same way before flying the autopilot on it.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from hfa_bus.channel import MessageQueue, publish_message
from hfa_bus.keys import Keys
from hfa_bus.messages import (
    ACTUATOR_FIELDS,
    ACTUATOR_RATE_FIELDS,
    ACTUATOR_WATCHDOG_S,
    FULL_STATE_VALID,
    OUTPUT_ONLY_VALID,
    ActuatorCommand,
    MeasurementMode,
    PlantModel,
    PlantStatus,
    Sensors,
    SyncMode,
    WatchdogState,
)
from hfa_bus.transport import Bus, Delivery
from hfa_bus.watchdog import CommandSilence

log = logging.getLogger("hfa_bus.hil.device")
STATUS_PERIOD_S = 0.5
_OUTPUT_ONLY_SIGNALS = frozenset(("airspeed_m_s", "d_airspeed_m_s2") + ACTUATOR_FIELDS
                                 + ACTUATOR_RATE_FIELDS)


class Device(Protocol):
    """What a bridge needs from the hardware (all values SI, as on the bus).

    ``read`` returns the ``Sensors`` fields other than ``step``, ``time_ns``,
    ``measurement_mode`` and ``valid_mask`` (the bridge fills those); signals the
    device cannot measure are NaN and the bridge masks them out in OUTPUT_ONLY mode.
    """

    def read(self) -> dict[str, float]:
        """Latest measurements, e.g. ``{"airspeed_m_s": 20.7, ..., "thrust_n": 31.2}``."""
        ...

    def write(self, command: ActuatorCommand) -> None:
        """Drive the actuators to ``command`` (already checked finite)."""
        ...

    def hold_safe(self) -> None:
        """Go to the safe actuator setting (trim) because commands stopped."""
        ...


@dataclass(frozen=True)
class BridgeConfig:
    """Bridge settings, checked at construction."""

    vehicle: str = "vfa1"
    sensor_hz: float = 100.0
    measurement: MeasurementMode = MeasurementMode.FULL_STATE
    eta0_rad: float = math.radians(5.0)
    """Reported in PlantStatus: the dihedral the device is trimmed at."""
    watchdog_s: float = ACTUATOR_WATCHDOG_S

    def __post_init__(self) -> None:
        Keys(self.vehicle)
        if not (math.isfinite(self.sensor_hz) and 0 < self.sensor_hz <= 10_000):
            raise ValueError(f"sensor rate must be in (0, 10000] Hz, got {self.sensor_hz}")
        if not (math.isfinite(self.watchdog_s) and self.watchdog_s > 0):
            raise ValueError(f"watchdog must be positive, got {self.watchdog_s}")

    @property
    def sensor_period_ns(self) -> int:
        return round(1e9 / self.sensor_hz)


class BridgeCore:
    """The bridge's bookkeeping, without clock or bus: steps, watchdog, counters."""

    def __init__(self, config: BridgeConfig) -> None:
        self.config = config
        self.step = 0
        self.watchdog = WatchdogState.NO_COMMAND_YET
        self.silence = CommandSilence()
        self.applied = self.dropped = self.late = self.timeouts = 0

    def sensors(self, reading: dict[str, float]) -> Sensors:
        """The ``Sensors`` message of the current step from a device reading."""
        full = self.config.measurement is MeasurementMode.FULL_STATE
        values = dict(reading)
        if not full:  # only V, dV/dt and the actuators are valid; the rest is NaN by contract
            for name in values:
                if name not in _OUTPUT_ONLY_SIGNALS:
                    values[name] = math.nan
        return Sensors(step=self.step, time_ns=self.step * self.config.sensor_period_ns,
                       measurement_mode=self.config.measurement,
                       valid_mask=FULL_STATE_VALID if full else OUTPUT_ONLY_VALID, **values)

    def accept(self, cmd: ActuatorCommand) -> bool:
        """Whether ``cmd`` may be written to the device (finite, not for a future step)."""
        if not all(math.isfinite(getattr(cmd, n)) for n in ACTUATOR_FIELDS):
            self.dropped += 1
            return False
        if cmd.step > self.step:
            self.dropped += 1  # answers a step we never published: a confused sender
            return False
        self.applied += 1
        self.silence.commanded()
        self.watchdog = WatchdogState.COMMANDED
        return True

    def look(self, wall_s: float) -> bool:
        """The watchdog clock's look, first thing every period (``CommandSilence``): True
        when the time since the last look was the bridge's own pause (not counted)."""
        return self.silence.look(wall_s, 1.0 / self.config.sensor_hz)

    def watchdog_tripped(self) -> bool:
        """True once when commands have been missing for ``watchdog_s`` (then hold safe)."""
        if self.watchdog is not WatchdogState.COMMANDED:
            return False
        if self.silence.silent_s > self.config.watchdog_s:
            self.watchdog = WatchdogState.HOLDING_TRIM
            self.timeouts += 1
            return True
        return False

    def status(self, decoder_drops: int = 0) -> PlantStatus:
        c = self.config
        return PlantStatus(step=self.step, time_ns=self.step * c.sensor_period_ns,
                           sync_mode=SyncMode.REALTIME, model=PlantModel.NONLINEAR,
                           watchdog=self.watchdog, paused=0, eta0_rad=c.eta0_rad,
                           speed_factor=1.0, sensor_period_ns=c.sensor_period_ns,
                           commands_applied=self.applied,
                           commands_dropped=self.dropped + decoder_drops,
                           commands_late=self.late, command_timeouts=self.timeouts)


class DeviceBridge:
    """Runs a :class:`Device` on a bus in real time (see the module docstring)."""

    def __init__(self, bus: Bus, config: BridgeConfig, device: Device, *,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.bus, self.config, self.device = bus, config, device
        self.core = BridgeCore(config)
        self.keys = Keys(config.vehicle)
        self.clock, self.sleep = clock, sleep
        self._stop = threading.Event()
        self._commands = MessageQueue(bus, self.keys.actuator_cmd, ActuatorCommand)
        self._token = bus.declare_liveliness(self.keys.alive_plant)
        self._last_status = -math.inf
        self._last_watchdog: WatchdogState | None = None

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        self._commands.close()
        self._token.close()

    def run(self, max_steps: int | None = None) -> None:
        """Serve until :meth:`stop` (or ``max_steps`` periods)."""
        period_s = 1.0 / self.config.sensor_hz
        next_wall = self.clock()
        steps = 0
        while not self._stop.is_set() and (max_steps is None or steps < max_steps):
            now = self.clock()
            if self.core.look(now):
                log.warning(self.core.silence.own_pause_note("bridge"))
            latest = None
            for cmd in self._commands.drain():
                if self.core.accept(cmd):
                    latest = cmd
            if latest is not None:
                self.device.write(latest)
            if self.core.watchdog_tripped():
                self.device.hold_safe()
            publish_message(self.bus, self.keys, self.core.sensors(self.device.read()),
                            delivery=Delivery.REALTIME)
            self._maybe_status(now)
            self.core.step += 1
            steps += 1
            next_wall += period_s
            delay = next_wall - self.clock()
            if delay > 0:
                self.sleep(delay)
            elif delay < -0.5:
                next_wall = self.clock()  # far behind (suspended?): resynchronise

    def _maybe_status(self, now: float) -> None:
        core = self.core
        if now - self._last_status >= STATUS_PERIOD_S or core.watchdog is not self._last_watchdog:
            publish_message(self.bus, self.keys, core.status(self._commands.drops.total))
            self._last_status, self._last_watchdog = now, core.watchdog


class LagDevice:
    """Stand-in hardware: a level flight state and actuators with a first-order lag.

    Each :meth:`read` moves the actuator positions u toward the command u_c by
    u += (u_c - u) * dt / tau (explicit Euler, ``dt`` = the read period) and reports
    du/dt = (u_c - u) / tau. The state (airspeed, angles) is constant: enough to
    exercise the bus, not a flight model.
    """

    TRIM = {"thrust_n": 30.0, "delta_ac_rad": 0.0, "delta_ao_rad": 0.0,
            "delta_ec_rad": 0.02, "delta_eo_rad": 0.0}

    def __init__(self, dt_s: float = 0.01, tau_s: float = 0.05,
                 airspeed_m_s: float = 20.7) -> None:
        self.dt_s, self.tau_s = dt_s, tau_s
        self.airspeed_m_s = airspeed_m_s
        self.position = dict(self.TRIM)
        self.target = dict(self.TRIM)

    def write(self, command: ActuatorCommand) -> None:
        self.target = {n: getattr(command, n) for n in ACTUATOR_FIELDS}

    def hold_safe(self) -> None:
        self.target = dict(self.TRIM)

    def read(self) -> dict[str, float]:
        rates = {n: (self.target[n] - self.position[n]) / self.tau_s for n in ACTUATOR_FIELDS}
        for n in ACTUATOR_FIELDS:
            self.position[n] += rates[n] * self.dt_s
        state = {"airspeed_m_s": self.airspeed_m_s, "alpha_rad": 0.05, "altitude_m": 12_000.0,
                 "theta_rad": 0.05, "q_rad_s": 0.0, "eta_rad": math.radians(5.0),
                 "eta_dot_rad_s": 0.0}
        derivs = dict.fromkeys(("d_airspeed_m_s2", "d_alpha_rad_s", "d_altitude_m_s",
                                "d_theta_rad_s", "d_q_rad_s2", "d_eta_rad_s",
                                "d_eta_dot_rad_s2"), 0.0)
        return {**state, **derivs, **self.position,
                **{f"d_{n}_s": rates[n] for n in ACTUATOR_FIELDS}}


__all__ = ["BridgeConfig", "BridgeCore", "Device", "DeviceBridge", "LagDevice"]
