"""The replay stub: stands in for the plant, publishing recorded payloads on its keys.

It declares the plant's liveliness token, publishes the recorded ``Sensors``
(and ``SensorBurst`` / ``PlantStatus`` / ``GroundTruth`` if recorded) byte for byte
under the chosen vehicle, and records every ``ActuatorCommand`` it receives (recording format of
:mod:`hfa_bus.hil.recording`), so a controller can be driven from recorded data
and its answers compared later. The recorded data does not react to the
commands: this is open-loop replay.

Timing:

- real time (default): record i is published at ``wall_ns_i / speed`` after the start;
- lockstep: each ``Sensors`` waits for the ``ActuatorCommand`` echoing its step
  (or ``answer_timeout_s``) before the next record goes out; the wall times of the
  recording are ignored.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from hfa_bus.codec import DecodeError, DropCounter, decode_header
from hfa_bus.hil.recording import Record, make_record
from hfa_bus.keys import Keys
from hfa_bus.messages import (
    DEFAULT_LOCKSTEP_TIMEOUT_S,
    ActuatorCommand,
    GroundTruth,
    PlantStatus,
    SensorBurst,
    Sensors,
)
from hfa_bus.transport import Bus, Delivery

REPLAYED_TOPICS: tuple[type, ...] = (Sensors, SensorBurst, PlantStatus, GroundTruth)
"""What the stub publishes; other recorded topics (e.g. commands) are skipped."""


def canonical_order(records: Sequence[Record], lookahead: int = 6) -> list[Record]:
    """``records`` with each ``SensorBurst`` moved just before the ``Sensors`` of its step.

    The plant publishes the burst of step k before the Sensors of step k, and a consumer
    pairs them when the Sensors arrives; a recorder hears the two keys on different
    threads, so about a quarter of the pairs were recorded the other way round (measured:
    504 of 1952). Only the next ``lookahead`` records are searched.
    """
    out = list(records)
    for i in range(len(out)):
        if out[i].topic is not Sensors or (step := _step_of(out[i].payload)) is None:
            continue
        for j in range(i + 1, min(i + 1 + lookahead, len(out))):
            if out[j].topic is SensorBurst and _step_of(out[j].payload) == step:
                out.insert(i, out.pop(j))
                break
    return out


def schedule(records: Sequence[Record], speed: float = 1.0) -> list[tuple[float, Record]]:
    """(due wall time in s after the start, record) for the plant-side records, in order.

    Records are put in :func:`canonical_order`; times are shifted so that the first
    replayed record is due at 0, and made non-decreasing (a record moved forward is due
    with the one it now precedes).
    """
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"replay speed must be positive, got {speed}")
    chosen = canonical_order([r for r in records if r.topic in REPLAYED_TOPICS])
    if not chosen:
        return []
    t0 = min(r.wall_ns for r in chosen)
    due = [(r.wall_ns - t0) / 1e9 / speed for r in chosen]
    for k in range(len(due) - 2, -1, -1):
        due[k] = min(due[k], due[k + 1])
    return list(zip(due, chosen, strict=True))


def _step_of(payload: bytes) -> int | None:
    """The header step of a recorded payload, ``None`` if it has no valid header."""
    try:
        return decode_header(payload).step
    except DecodeError:
        return None


@dataclass
class ReplayResult:
    published: int = 0
    sensors_published: int = 0
    answered: int = 0
    """Lockstep: Sensors answered in time by a command echoing their step."""
    commands: int = 0
    commands_dropped: int = 0


class ReplayStub:
    """Replays ``records`` on ``keys`` (see the module docstring); :meth:`run` blocks."""

    def __init__(self, bus: Bus, keys: Keys, records: Sequence[Record], *, speed: float = 1.0,
                 lockstep: bool = False, answer_timeout_s: float = DEFAULT_LOCKSTEP_TIMEOUT_S,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.bus, self.keys = bus, keys
        self.plan = schedule(records, speed)
        self.lockstep = lockstep
        self.answer_timeout_s = answer_timeout_s
        self.clock, self.sleep = clock, sleep
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._answered = threading.Condition(self._lock)
        self._last_answer_step = -1
        self.commands: list[Record] = []
        self.drops = DropCounter(keys.actuator_cmd)
        self._start = clock()
        self._delivery = Delivery.LOCKSTEP if lockstep else Delivery.REALTIME
        self._sub = bus.subscribe(keys.actuator_cmd, self._on_command)
        self._token = bus.declare_liveliness(keys.alive_plant)

    def stop(self) -> None:
        self._stop.set()
        with self._answered:
            self._answered.notify_all()

    def close(self) -> None:
        self._sub.close()
        self._token.close()

    def wait_for_peer(self, role: str, timeout_s: float) -> bool:
        """Block until the liveliness token ``alive/<role>`` (e.g. the autopilot) is seen.

        Replaying before the consumer is on the bus would lose the first records.
        Returns False after ``timeout_s`` (or on :meth:`stop`).
        """
        seen = threading.Event()
        handle = self.bus.watch_liveliness(self.keys.alive(role),
                                           lambda _k, alive: alive and seen.set())
        try:
            deadline = self.clock() + timeout_s
            while not seen.is_set() and not self._stop.is_set():
                left = deadline - self.clock()
                if left <= 0:
                    return False
                seen.wait(min(left, 0.05))
            return seen.is_set()
        finally:
            handle.close()

    def _on_command(self, _key: str, payload: bytes) -> None:
        rec = make_record(round((self.clock() - self._start) * 1e9), ActuatorCommand, payload)
        cmd = self.drops.decode(payload, ActuatorCommand)
        with self._answered:
            self.commands.append(rec)
            if cmd is not None:
                self._last_answer_step = cmd.step
                self._answered.notify_all()

    def _wait_answer(self, step: int) -> bool:
        # A real wait on the condition (not the injected clock): the answer comes from
        # another thread, and polling with sleep() would add its latency to every step.
        with self._answered:
            return self._answered.wait_for(
                lambda: self._last_answer_step == step or self._stop.is_set(),
                timeout=self.answer_timeout_s) and self._last_answer_step == step

    def run(self) -> ReplayResult:
        """Publish the whole plan (or until :meth:`stop`); the result counts what happened."""
        result = ReplayResult()
        start = self.clock()
        for due, rec in self.plan:
            if self._stop.is_set():
                break
            if not self.lockstep:
                while (left := start + due - self.clock()) > 0 and not self._stop.is_set():
                    self.sleep(min(left, 0.05))
            streamed = rec.topic in (Sensors, SensorBurst, GroundTruth)
            delivery = self._delivery if streamed else None
            self.bus.publish(self.keys.topic(rec.topic), rec.payload, delivery=delivery)
            result.published += 1
            if rec.topic is Sensors:
                result.sensors_published += 1
                step = _step_of(rec.payload)
                if self.lockstep and step is not None and self._wait_answer(step):
                    result.answered += 1
        with self._lock:
            result.commands = len(self.commands)
        result.commands_dropped = self.drops.total
        return result
