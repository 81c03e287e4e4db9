"""The autopilot service: the only part of the autopilot with a clock, a bus and threads.

Each ``Sensors`` message is answered at once with an ``ActuatorCommand``
echoing its step (lockstep-safe). A data watchdog (no usable sensors for
``data_timeout_s``) and the plant's liveliness token both drive FAILSAFE.
Learning solves run on a worker thread, so the control loop never blocks;
their result is applied (or rejected, with its reason) by the loop thread.
An applied gain and its diagnostics are persisted atomically in the state
directory and reloaded at start.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor

from autopilot.boundary import command_payload, measurement_from_view
from autopilot.burst_feed import BurstFeed
from autopilot.core import AutopilotCore
from autopilot.outcome import Outcome
from autopilot.records import (
    EPISODE_RECORD,
    GAIN_RECORD,
    episode_record,
    gain_record,
    jsonable,
)
from autopilot.state_store import StateStore
from hfa_bus import (
    AutopilotMode,
    AutopilotStatus,
    Bus,
    Delivery,
    DropCounter,
    Keys,
    PlantStatus,
    Sensors,
    SensorSetId,
    SimAction,
    SimControl,
    SimSensors,
    publish_message,
    subscribe_messages,
)
from hfa_bus.units import FT_TO_M

log = logging.getLogger("autopilot.service")
STATUS_PERIOD_S = 0.5
HOUSEKEEPING_PERIOD_S = 0.04
"""Period of the loop thread's timers (watchdog, solver hand-off, events, status). At
0.01 s its 100 wake-ups a second were a tenth of an idle vehicle's CPU (issue 13); 40 ms
is well inside the 0.5 s data watchdog and a solve's own duration."""
TRIM_ETA_RANGE_RAD = (0.0, math.radians(40.0))
"""Trim dihedrals a simulated plant can move to (its trims exist from 0 to 40 deg)."""


class AutopilotService:
    """Runs an ``AutopilotCore`` on a bus; ``run()`` blocks until ``stop()``."""

    def __init__(self, bus: Bus, core: AutopilotCore, vehicle: str, store: StateStore,
                 clock: Callable[[], float] = time.monotonic,
                 data_timeout_s: float = 0.5, solver=None) -> None:
        self.bus = bus
        self.core = core
        self.keys = Keys(vehicle)
        self.store = store
        self.clock = clock
        self.data_timeout_s = data_timeout_s
        self.lock = threading.RLock()
        """Guards ``core``: MAVLink handlers call in from other threads."""
        self._stop = threading.Event()
        # Per-step streams as float views (codec.decode_floats): no message objects. Each
        # Sensors message is answered on the thread that delivers it (no hand-off to the
        # loop thread: measured 55 us per step in lockstep); the loop keeps the timers.
        self.sensor_drops = DropCounter(self.keys.sensors)
        self.bursts = BurstFeed(bus, self.keys.sensor_burst, core.wants_bursts, clock)
        self._token = bus.declare_liveliness(self.keys.alive_autopilot)
        self._plant_alive = False
        self._watch = bus.watch_liveliness(self.keys.alive_plant, self._on_plant_liveliness)
        self.plant_status: PlantStatus | None = None
        """The plant's latest ``PlantStatus`` (its trim dihedral, sync mode, watchdog)."""
        self._plant_status_sub = subscribe_messages(bus, self.keys.plant_status, PlantStatus,
                                                    self._on_plant_status)
        self._sim_requests = 0
        self.solver = solver
        """A ``SolverProcess`` (``python -m autopilot``): solves and the episode record in
        a process of their own, so that they never hold the control path's interpreter
        lock. None (tests): a worker thread here."""
        self._saves: list = []
        """The solver process's saves of the records of ``_pending_result``."""
        self._pending_result = None
        """A verdict waiting for its records to be saved before the core takes it."""
        self._pool = (ThreadPoolExecutor(max_workers=1, thread_name_prefix="irl-solve")
                      if solver is None else None)
        self._future: Future | None = None
        self._last_sensor_wall = -math.inf
        self._last_status_wall = -math.inf
        self._last_mode = None
        self.last_step = 0
        self.last_time_ns = 0
        self.event_log: list[str] = []
        self.on_event: Callable[[str], None] | None = None
        self.tick_hooks: list[Callable[[], None]] = []
        """Called from the loop thread once per iteration (outside the lock)."""
        self.last_measurement = None
        self.last_solve_s = float("nan")
        self.started_wall = clock()
        # Last: a sample may be answered before __init__ returns (a plant already running in
        # real time), and everything the step touches must exist by then.
        self._sensors = bus.subscribe(self.keys.sensors, self._on_sensor_sample)

    # -- liveliness ---------------------------------------------------------------------
    def _on_plant_liveliness(self, _key: str, alive: bool) -> None:
        self._plant_alive = alive
        if not alive:
            with self.lock:
                self.core.sensors_lost()
            self.emit("plant lost (liveliness): failsafe")

    def _on_plant_status(self, msg: PlantStatus) -> None:
        self.plant_status = msg

    # -- requests -----------------------------------------------------------------------
    def start_learning(self) -> Outcome:
        with self.lock:
            if not self._plant_alive and self.clock() - self._last_sensor_wall > 1.0:
                return Outcome.denied("no plant: learning needs live sensors")
        # The run's integrals take the sub-samples: subscribe to bursts first and give the
        # plant a moment to see it (its next step; measured 0.6 ms through a router).
        self.bursts.hold()
        with self.lock:
            return self.core.start_learning()

    def request_trim_move(self, eta_rad: float) -> Outcome:
        """Ask a simulated plant to move its trim dihedral in flight (``SimControl``
        ``SET_ETA``; ArduPilot SITL's SIM_* parameters do the same for its vehicle). The
        plant ramps the airframe's configuration and the autopilot keeps flying; refused
        while learning (the move would be in the data) or without a plant; a refusal is
        also announced (STATUSTEXT)."""
        outcome = self._trim_move_problem(eta_rad)
        if not outcome.accepted:
            self.emit(f"trim move refused: {outcome.reason}")
            return outcome
        self._sim_requests += 1
        publish_message(self.bus, self.keys, SimControl(
            self._sim_requests, self.last_time_ns, SimAction.SET_ETA, 0, float(eta_rad),
            math.nan))
        self.emit(f"trim dihedral {math.degrees(eta_rad):.2f} deg requested")
        return Outcome.ok()

    def request_sensor_set(self, sensor_set: int, scale: float) -> Outcome:
        """Ask a simulated plant to fly on another sensor set (``SimSensors``; SIM_SENSORS,
        SIM_SNS_SCALE): the noise a real vehicle's sensors would have."""
        try:
            sid = SensorSetId(sensor_set)
        except ValueError:
            return Outcome.denied(f"no sensor set {sensor_set}")
        if not (math.isfinite(scale) and 0.0 <= scale <= 100.0):
            return Outcome.denied("sensor scale must be in 0..100")
        self._sim_requests += 1
        publish_message(self.bus, self.keys, SimSensors(self._sim_requests, self.last_time_ns,
                                                        sid, 0, float(scale)))
        self.emit(f"sensor set {sid.name.lower()} x{scale:g} requested")
        return Outcome.ok()

    def _trim_move_problem(self, eta_rad: float) -> Outcome:
        lo, hi = TRIM_ETA_RANGE_RAD
        if not math.isfinite(eta_rad) or not lo <= eta_rad <= hi:
            return Outcome.denied(f"trim dihedral must be in {math.degrees(lo):.0f}.."
                                  f"{math.degrees(hi):.0f} deg")
        with self.lock:
            if self.core.modes.mode is AutopilotMode.LEARNING:
                return Outcome.denied("learning: move the trim after it")
        if not self._plant_alive and self.clock() - self._last_sensor_wall > 1.0:
            return Outcome.denied("no plant")
        return Outcome.ok()

    # -- loop ---------------------------------------------------------------------------
    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        if self.solver is not None:
            self.solver.close()
        self.bursts.sync(False)
        for h in (self._sensors, self._token, self._watch, self._plant_status_sub):
            h.close()
        # What the bus brought in, for the post-mortem: malformed payloads are only counted
        # (and logged at most every 5 s) while running.
        for drops in (self.sensor_drops, self.bursts.drops):
            log.info("bus payloads %s", drops.summary())

    def emit(self, text: str) -> None:
        """Say ``text``: the event log, the log, and ``on_event`` (STATUSTEXT)."""
        self.event_log.append(text)
        log.info("%s", text)
        if self.on_event is not None:
            try:
                self.on_event(text)
            except Exception:  # a listener must never break the loop
                log.exception("event listener failed")

    def _on_sensor_sample(self, _key: str, payload: bytes) -> None:
        view = self.sensor_drops.decode_floats(payload, Sensors)
        if view is None or self._stop.is_set():
            return
        try:
            self._on_sensors(view, self.clock())
        except Exception:  # the delivering thread must survive anything
            log.exception("control step failed; the last command holds")

    def run(self, max_wall_s: float | None = None) -> None:
        """Timers and housekeeping until ``stop()``: the data watchdog, the learning solver,
        events, tick hooks and status. Sensors are answered as they arrive (see above)."""
        t_end = None if max_wall_s is None else self.clock() + max_wall_s
        while not self._stop.is_set() and (t_end is None or self.clock() < t_end):
            # Not woken per sample: a loop thread running beside every control step only
            # competes with it for the GIL.
            if self._stop.wait(HOUSEKEEPING_PERIOD_S):
                break
            now = self.clock()
            self._watch_data(now)
            self._service_learning()
            self.bursts.sync()
            if self.solver is not None:
                self._service_saves()
            self._drain_events()
            self._run_tick_hooks()
            mode = self.core.modes.mode
            if now - self._last_status_wall >= STATUS_PERIOD_S or mode is not self._last_mode:
                self._publish_status()
                self._last_status_wall = now
                self._last_mode = mode

    def _watch_data(self, now: float) -> None:
        """FAILSAFE after ``data_timeout_s`` without a usable sample."""
        if now - self._last_sensor_wall <= self.data_timeout_s:
            return
        with self.lock:
            # Read again under the lock: the first sample may have been stepped meanwhile
            # (NO_PLANT -> HOLD); a failsafe then was a start-up race (seen in the bus fuzz test).
            if now - self._last_sensor_wall <= self.data_timeout_s:
                return
            was = self.core.modes.mode
            self.core.sensors_lost()
            if self.core.modes.mode is not was:
                self.emit(f"no sensors for {self.data_timeout_s:.1f} s: failsafe")

    def _on_sensors(self, view, now: float) -> None:
        m = measurement_from_view(view)
        burst = self.bursts.for_step(m.step)
        with self.lock:
            u = self.core.step(m, burst)
            self.last_measurement = m
            if u is not None and m.usable:  # under the lock: the data watchdog reads both
                self._last_sensor_wall = now
        self.last_step, self.last_time_ns = m.step, m.time_ns
        if u is not None:
            self.bus.publish(self.keys.actuator_cmd, command_payload(m.step, m.time_ns, u),
                             delivery=Delivery.LOCKSTEP)

    def _service_learning(self) -> None:
        if self._pending_result is not None:
            # A result waits for its records to be saved (``_service_saves``); the core
            # still shows the episode SOLVING until then, and must not be solved twice.
            return
        if self._future is None:
            with self.lock:
                job = self.core.pending_solve()
            if job is not None:  # handed over outside the lock: a few MB to copy
                self._future = (self._pool.submit(job.timed) if self.solver is None else
                                self.solver.submit("solve", job))
            return
        with self.lock:
            if not self._future.done():
                return
            fut, self._future = self._future, None
            try:
                result, self.last_solve_s = fut.result()
            except Exception as exc:  # the solver must not take the autopilot down
                log.exception("learning solver failed")
                self.core.abort_learning(f"solver error: {exc}")
                return
            data = self.core.episode.data() if self.core.episode is not None else None
            if self.solver is None:
                self._finish(result, data)
                return
            # Records first, in the worker, then the verdict: a ground station acked "done"
            # reads last_episode.json and learned_gain.json as they are after this run.
            verdict = self.core.judge(result)
            records = [(EPISODE_RECORD, episode_record(self.core, verdict, data,
                                                       verdict.accepted, self.last_solve_s))]
            if verdict.accepted:
                records.append((GAIN_RECORD, gain_record(self.core.s.algorithm, verdict)))
            self._pending_result = verdict
        self._saves = [self.solver.submit("save", *r) for r in records]  # outside the lock

    def _service_saves(self) -> None:
        """The solver process's saves of a result done: hand the result to the core."""
        if self._pending_result is None or not all(f.done() for f in self._saves):
            return
        for f in self._saves:
            if f.exception() is not None:
                self.emit(f"learning records NOT persisted: {f.exception()}")
        with self.lock:
            result, self._pending_result, self._saves = self._pending_result, None, []
            self.core.finish_learning(result)
            # Still under the lock: a ground station acked "done" must not read the
            # parameter mirror (IRL_K_VALID, IRL_K*) from before the result.
            self._run_tick_hooks()

    def _finish(self, result, data) -> None:
        """Hand a result to the core and persist here (no solver process: tests)."""
        applied = self.core.finish_learning(result)
        verdict = self.core.last_result or result  # after the core's own checks
        self._persist_episode(verdict, data, applied)
        if applied:
            self._persist(verdict)
        # Still under the lock: a ground station acked "done" must not read the
        # parameter mirror (IRL_K_VALID, IRL_K*) from before the result.
        self._run_tick_hooks()

    def _run_tick_hooks(self) -> None:
        for hook in self.tick_hooks:
            try:
                hook()
            except Exception:  # a hook must never stop the control loop
                log.exception("tick hook failed")

    def _persist(self, result) -> None:
        record = gain_record(self.core.s.algorithm, result)
        try:
            self.store.save(GAIN_RECORD, jsonable(record))
        except Exception as exc:
            self.emit(f"learned gain NOT persisted: {exc}")

    def _persist_episode(self, result, data, applied: bool) -> None:
        """The last episode's data and diagnostics (accepted or not), for reports and
        post-mortems: the IRL data rows, the P_i / K_i history and the verdict."""
        try:
            record = episode_record(self.core, result, data, applied, self.last_solve_s)
            self.store.save(EPISODE_RECORD, jsonable(record))
        except Exception as exc:
            self.emit(f"learning data NOT persisted: {exc}")

    def _drain_events(self) -> None:
        with self.lock:
            events = self.core.drain_events()
        for e in events:
            self.emit(e)

    def _publish_status(self) -> None:
        with self.lock:
            core = self.core
            phase = core.episode.phase if core.episode is not None else 0
            msg = AutopilotStatus(self.last_step, self.last_time_ns, core.modes.mode, phase,
                                  core.setpoint_ft_s * FT_TO_M, core.gain_updates)
        publish_message(self.bus, self.keys, msg)
