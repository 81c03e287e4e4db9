"""Telemetry log writer in the .tlog format MAVProxy and pymavlink read.

Each record is an 8-byte big-endian timestamp (microseconds since the Unix epoch) followed by
one raw MAVLink frame; both directions go into the same file (as MAVProxy's own tlogs).
"""

from __future__ import annotations

import os
import struct
import threading
import time
from collections.abc import Callable

_STAMP = struct.Struct(">Q")


def record(frame: bytes, unix_time_s: float) -> bytes:
    return _STAMP.pack(max(0, int(unix_time_s * 1e6))) + frame


class TlogWriter:
    """Append frames to ``path``; thread-safe; flushes at most every ``flush_s`` seconds."""

    def __init__(self, path: str | os.PathLike[str], clock: Callable[[], float] = time.time,
                 flush_s: float = 0.5):
        self._f = open(path, "ab")  # noqa: SIM115 - owned until close()
        self._clock = clock
        self._lock = threading.Lock()
        self._flush_s = flush_s
        self._last_flush = clock()

    def write(self, frame: bytes) -> None:
        now = self._clock()
        with self._lock:
            if self._f.closed:
                return
            self._f.write(record(frame, now))
            if now - self._last_flush >= self._flush_s:
                self._f.flush()
                self._last_flush = now

    def close(self) -> None:
        with self._lock:
            if not self._f.closed:
                self._f.close()
