"""Record what a vehicle's plant (or device) publishes, for the replay stub.

:class:`Recorder` subscribes to the plant-side keys (Sensors, SensorBurst,
PlantStatus, GroundTruth by default) and keeps every payload as heard, with its wall arrival
time; :meth:`Recorder.save` writes the recording format of
:mod:`hfa_bus.hil.recording`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from hfa_bus.hil.recording import Record, make_record, write_recording
from hfa_bus.keys import Keys
from hfa_bus.messages import GroundTruth, PlantStatus, SensorBurst, Sensors
from hfa_bus.transport import Bus

PLANT_TOPICS: tuple[type, ...] = (Sensors, SensorBurst, PlantStatus, GroundTruth)


class Recorder:
    """Keeps payloads heard on ``topics`` of ``keys`` until :meth:`close`.

    Parameters
    ----------
    clock
        Wall clock in seconds (monotonic); record times are relative to construction.
    """

    def __init__(self, bus: Bus, keys: Keys, topics: Sequence[type] = PLANT_TOPICS,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._start = clock()
        self._lock = threading.Lock()
        self.records: list[Record] = []
        self._handles = [bus.subscribe(keys.topic(t), self._on(t)) for t in topics]

    def _on(self, topic: type) -> Callable[[str, bytes], None]:
        def on_sample(_key: str, payload: bytes) -> None:
            wall_ns = round((self._clock() - self._start) * 1e9)
            rec = make_record(wall_ns, topic, payload)
            with self._lock:
                self.records.append(rec)
        return on_sample

    def count(self, topic: type) -> int:
        with self._lock:
            return sum(1 for r in self.records if r.topic is topic)

    def close(self) -> None:
        for h in self._handles:
            h.close()

    def save(self, path: str | Path) -> int:
        """Write the recording to ``path`` (records sorted by wall time); returns the count."""
        with self._lock:
            records = sorted(self.records, key=lambda r: r.wall_ns)
        with open(path, "wb") as f:
            return write_recording(f, records)


def record(bus: Bus, keys: Keys, seconds: float, out: str | Path, *,
           topics: Sequence[type] = PLANT_TOPICS, clock: Callable[[], float] = time.monotonic,
           sleep: Callable[[float], None] = time.sleep,
           stop: threading.Event | None = None) -> dict[str, int]:
    """Record ``seconds`` of wall time (or until ``stop``) into ``out``; counts per topic."""
    rec = Recorder(bus, keys, topics, clock)
    end = clock() + seconds
    stop = stop or threading.Event()
    try:
        while not stop.is_set() and (left := end - clock()) > 0:
            sleep(min(left, 0.1))
    finally:
        rec.close()
    rec.save(out)
    return {t.__name__: rec.count(t) for t in topics}
