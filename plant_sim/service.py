"""The plant service: the only part of plant_sim with a clock and a bus.

Lockstep (deterministic, faster than real time): publish ``Sensors`` for step
k, wait for the ``ActuatorCommand`` echoing step k (older steps are counted
late and skipped), apply it, advance one sensor period. A wait longer than
``lockstep_timeout_s`` holds the last command and is counted and reported
(``WatchdogState.HOLDING_LAST``).

Real time: advance one sensor period every ``sensor_period_s / speed`` of
wall time, applying the latest command; with no valid command for
``watchdog_s`` after the first one the trim actuators are held (``HOLDING_TRIM``;
before the first, ``NO_COMMAND_YET`` holds them; the time is counted as
``hfa_bus.watchdog`` says).

Both: ``SimControl`` requests (reset to a trim, pause, resume, speed) are
served between steps, ``PlantStatus`` is published about every 0.5 s and on
change, and the liveliness token ``alive/plant`` is held while running.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable

from hfa_bus import (
    ActuatorCommand,
    Bus,
    Delivery,
    DropCounter,
    Keys,
    MessageQueue,
    PolledMessages,
    SimAction,
    SimControl,
    SimSensors,
    SyncMode,
    WatchdogState,
    publish_message,
)
from hfa_bus.watchdog import CommandSilence
from plant_sim.boundary import command_floats_to_imperial
from plant_sim.core import PlantConfig, PlantCore, warm_up_compiled
from plant_sim.sensors import SensorSetName, sensor_set

log = logging.getLogger("plant_sim.service")
STATUS_PERIOD_S = 0.5
LOCKSTEP_POLL_S = 0.01
"""Event-driven lockstep: how often the loop thread serves controls, status and timeouts."""
TRUTH_CHECK_PERIOD_S = 0.1
"""How often the plant asks whether anybody subscribes to ``GroundTruth``."""


class PlantService:
    """Runs a ``PlantCore`` on a bus; ``run()`` blocks until ``stop()``.

    Parameters
    ----------
    bus
        Any ``hfa_bus.Bus`` (zenoh in production, in-memory in tests).
    config
        The plant configuration.
    clock, sleep
        Wall-clock source and sleeper (injected so tests can drive time).
    """

    def __init__(self, bus: Bus, config: PlantConfig,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.bus = bus
        self.config = config
        self.core = PlantCore(config)
        self.keys = Keys(config.vehicle)
        self.clock = clock
        self.sleep = sleep
        self._stop = threading.Event()
        self._silence = CommandSilence()
        """The real-time watchdog's clock."""
        self._warm = False
        """Whether the numba paths are compiled (``warm_up_compiled``, once, before a loop)."""
        self._delivery = (Delivery.LOCKSTEP if config.sync is SyncMode.LOCKSTEP
                          else Delivery.REALTIME)
        self._command_drops = DropCounter(self.keys.actuator_cmd)
        # Lockstep on an asynchronous bus (zenoh) is event driven: the command for the
        # awaited step is applied, and the next step published, on the thread that
        # delivers it (no hand-off to a waiting loop: ~50 us per step). A synchronous bus
        # (in-memory) would nest every step inside the previous one, so it keeps the loop.
        self._event_driven = config.sync is SyncMode.LOCKSTEP and not bus.synchronous
        self._ls_lock = threading.RLock()
        """Guards the core in event-driven lockstep (delivery thread vs loop thread)."""
        self._awaiting: int | None = None
        self._published_at = -math.inf
        self._steps = 0
        self._max_steps: int | None = None
        self._done = threading.Event()
        self._truth_wanted = True
        self._truth_check_at = -math.inf
        if self._event_driven:
            self._commands = None
            self._command_handle = bus.subscribe(self.keys.actuator_cmd, self._on_command)
        elif config.sync is SyncMode.REALTIME:
            # Read once per tick: no thread woken per command (issue 13, CPU per vehicle).
            self._commands = PolledMessages(bus, self.keys.actuator_cmd, ActuatorCommand,
                                            self._command_drops)
            self._command_handle = None
        else:
            self._commands = MessageQueue(bus, self.keys.actuator_cmd, ActuatorCommand,
                                          self._command_drops)
            self._command_handle = None
        self._control_drops = DropCounter(self.keys.sim_control)
        self._controls = MessageQueue(bus, self.keys.sim_control, SimControl,
                                      self._control_drops)
        self._sensor_requests = MessageQueue(bus, self.keys.sim_sensors, SimSensors)
        self._token = bus.declare_liveliness(self.keys.alive_plant)
        self._last_status_wall = -math.inf
        self._last_watchdog = None
        self._departures = 0

    # -- control ----------------------------------------------------------------------
    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        for h in (self._commands, self._command_handle, self._controls,
                  self._sensor_requests, self._token):
            if h is not None:
                h.close()
        # What the bus brought in, for the post-mortem: malformed payloads are only counted
        # (and logged at most every 5 s) while running.
        for drops in (self._command_drops, self._control_drops):
            log.info("bus payloads %s", drops.summary())

    # -- publishing -------------------------------------------------------------------
    def _publish_step(self) -> None:
        # The burst first: an autopilot answering Sensors at once then has its sub-samples.
        # Payloads are built from arrays (codec.encode_floats): this is the per-step path.
        # Bursts only while somebody subscribes (2.6 us to ask, through a router too): an
        # autopilot flying Algorithm 1 idle takes none, and the burst was half of a
        # vehicle's per-step messages (issue 13: 15-20 % of its CPU and the router's).
        if self.bus.has_subscribers(self.keys.sensor_burst):
            self.bus.publish(self.keys.sensor_burst, self.core.burst_payload(),
                             delivery=self._delivery)
        self.bus.publish(self.keys.sensors, self.core.sensors_payload(),
                         delivery=self._delivery)

    def _publish_truth(self) -> None:
        # After the sensors: in lockstep it goes out while the autopilot computes. Only
        # built when somebody listens (an observer, a recorder): it cost 1.3x of the
        # lockstep rate on this 2-core machine (19.5x without, 18x with, measured).
        if self.clock() >= self._truth_check_at:
            self._truth_wanted = self.bus.has_subscribers(self.keys.ground_truth)
            self._truth_check_at = self.clock() + TRUTH_CHECK_PERIOD_S
        if self._truth_wanted:
            self.bus.publish(self.keys.ground_truth, self.core.ground_truth_payload(),
                             delivery=self._delivery)

    def _publish_status(self, force: bool = False) -> None:
        now = self.clock()
        core = self.core
        if core.resets_on_divergence != self._departures:
            self._departures = core.resets_on_divergence
            log.warning("%s; reset to the trim at eta = %.2f deg", core.last_departure,
                        math.degrees(core.eta0_rad))
            force = True
        if force or now - self._last_status_wall >= STATUS_PERIOD_S or (
                core.watchdog is not self._last_watchdog):
            # Summed here, not every step: it walks the drop counters (issue 13, CPU).
            core.commands_dropped = self._command_drops.total + core.rejected_nonfinite
            publish_message(self.bus, self.keys, core.status())
            self._last_status_wall = now
            self._last_watchdog = core.watchdog

    def _serve_controls(self) -> None:
        for req in self._controls.drain():
            self._handle_control(req)
        for req in self._sensor_requests.drain():
            try:
                sset = sensor_set(SensorSetName(int(req.sensor_set)), req.scale)
                self.core.set_sensors(sset)
                log.info("sensor set now %s", sset.name)
            except ValueError as exc:  # keep flying on the set in use, say why
                log.warning("sensor set refused: %s", exc)

    def _handle_control(self, req: SimControl) -> None:
        core = self.core
        if req.action is SimAction.RESET_TO_TRIM:
            try:
                core.reset(req.eta_rad)
                log.info("reset to the trim at eta = %.3f deg", math.degrees(req.eta_rad))
            except Exception as exc:  # bad eta: keep flying, say why
                log.warning("reset refused: %s", exc)
        elif req.action is SimAction.SET_ETA:
            try:
                took = core.move_trim(req.eta_rad)
                log.info("moving the trim to eta = %.3f deg over %.1f s",
                         math.degrees(req.eta_rad), took)
            except ValueError as exc:  # no trim there, or the linear plant: keep flying
                log.warning("trim move refused: %s", exc)
        elif req.action is SimAction.PAUSE:
            core.paused = True
        elif req.action is SimAction.RESUME:
            core.paused = False
        elif req.action is SimAction.SET_SPEED:
            if math.isfinite(req.speed_factor) and 1e-3 <= req.speed_factor <= 1e3:
                core.speed_factor = req.speed_factor
            else:
                log.warning("speed factor %r refused (0.001..1000)", req.speed_factor)
        self._publish_status(force=True)

    # -- loops ------------------------------------------------------------------------
    def run(self, max_steps: int | None = None) -> None:
        """Serve until ``stop()`` (or ``max_steps`` sensor periods, for tests)."""
        if not self._warm:  # compiling numba code in the loop stalled it for seconds
            warm_up_compiled(self.config)
            self._warm = True
        log.info("plant %s running (%s, %s, %s)", self.config.vehicle, self.config.sync.name,
                 self.config.model.name, self.config.measurement.name)
        try:
            if self.config.sync is SyncMode.LOCKSTEP:
                self._run_lockstep(max_steps)
            else:
                self._run_realtime(max_steps)
        finally:
            self._publish_status(force=True)

    def _wait_command(self, step: int, timeout_s: float) -> ActuatorCommand | None:
        deadline = self.clock() + timeout_s
        while not self._stop.is_set():
            remaining = deadline - self.clock()
            if remaining <= 0:
                return None
            cmd = self._commands.get(timeout=min(remaining, 0.05))
            if cmd is None:
                continue
            if cmd.step == step:
                return cmd
            if cmd.step < step:
                self.core.commands_late += 1
        return None

    # -- event-driven lockstep (asynchronous buses) -------------------------------------
    def _on_command(self, _key: str, payload: bytes) -> None:
        view = self._command_drops.decode_floats(payload, ActuatorCommand)
        if view is None:
            return
        with self._ls_lock:
            core = self.core
            step = view.header.step
            if self._awaiting is None or step != self._awaiting:
                if step < core.step:
                    core.commands_late += 1
                return
            core.apply_command_imperial(step, command_floats_to_imperial(view.floats))
            self._finish_step()

    def _publish_and_await(self) -> None:
        self._publish_step()
        self._publish_truth()
        self._awaiting = self.core.step
        self._published_at = self.clock()

    def _finish_step(self) -> None:
        """Advance one period (lock held) and publish the next step unless done."""
        self._awaiting = None
        self.core.advance()
        self._steps += 1
        if self._stop.is_set() or (self._max_steps is not None
                                   and self._steps >= self._max_steps):
            self._done.set()
            return
        self._publish_and_await()

    def _run_lockstep_events(self, max_steps: int | None) -> None:
        core = self.core
        with self._ls_lock:
            self._steps, self._max_steps = 0, max_steps
            self._done.clear()
            if max_steps is not None and max_steps <= 0:
                return
        while not self._stop.is_set() and not self._done.is_set():
            with self._ls_lock:
                self._serve_controls()
                if core.paused:
                    self._awaiting = None
                elif self._awaiting != core.step and not self._done.is_set():
                    self._publish_and_await()  # first step, after a reset or a resume
                elif (self._awaiting is not None
                      and self.clock() - self._published_at > self.config.lockstep_timeout_s):
                    core.note_timeout()  # the last command holds
                    self._finish_step()
            self._publish_status()
            self._done.wait(LOCKSTEP_POLL_S)
        with self._ls_lock:
            self._awaiting = None

    def _run_lockstep(self, max_steps: int | None) -> None:
        if self._event_driven:
            self._run_lockstep_events(max_steps)
            return
        core = self.core
        steps = 0
        while not self._stop.is_set() and (max_steps is None or steps < max_steps):
            self._serve_controls()
            if core.paused:
                self._publish_status()
                self.sleep(0.02)
                continue
            self._publish_step()
            self._publish_truth()
            cmd = self._wait_command(core.step, self.config.lockstep_timeout_s)
            if cmd is None:
                if self._stop.is_set():
                    break
                core.note_timeout()
            else:
                core.apply_command(cmd)
            core.advance()
            steps += 1
            self._publish_status()

    def _run_realtime(self, max_steps: int | None) -> None:
        core = self.core
        steps = 0
        silence = self._silence
        next_wall = self.clock()
        while not self._stop.is_set() and (max_steps is None or steps < max_steps):
            self._serve_controls()
            now = self.clock()
            period_s = self.config.sensor_period_s / core.speed_factor
            if silence.look(now, period_s, publishing=not core.paused):
                log.warning(silence.own_pause_note("plant"))
            for cmd in self._commands.drain():
                if core.apply_command(cmd):
                    silence.commanded()
            # Armed by the first command (hfa_bus.watchdog says why).
            if silence.silent_s > self.config.watchdog_s and (
                    core.watchdog is WatchdogState.COMMANDED):
                core.hold_trim()
                core.command_timeouts += 1
                log.warning("no actuator command for %.2f s: holding trim", silence.silent_s)
            if not core.paused:
                core.advance()
                steps += 1
                self._publish_step()
                self._publish_truth()
            self._publish_status()
            next_wall += period_s
            delay = next_wall - self.clock()
            if delay > 0:
                self.sleep(delay)
            elif delay < -0.5:
                next_wall = self.clock()  # far behind (suspended?): resynchronise
