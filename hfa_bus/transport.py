"""The transport interface every bus implementation provides.

Services take a :class:`Bus` as an argument: :class:`hfa_bus.memory.MemoryBus`
in unit tests, :class:`hfa_bus.zenoh_bus.ZenohBus` in real runs. The bus moves
opaque bytes; encoding is the codec's job (:mod:`hfa_bus.codec`), and the typed
helpers of :mod:`hfa_bus.channel` combine both.

Contract of every implementation
--------------------------------
- ``publish`` never blocks indefinitely in ``Delivery.REALTIME``; in
  ``Delivery.LOCKSTEP`` it may wait for congestion to clear (nothing is dropped).
- Callbacks may run on another thread. An exception raised by a callback is
  logged and counted in ``callback_errors``; it never reaches the transport or
  the publisher.
- ``watch_liveliness`` reports tokens that are already alive (``alive=True``)
  and then every change; a token disappears (``alive=False``) when its owner
  undeclares it, closes, or dies.
- Handles are closed with ``close()``; closing twice is harmless. ``Bus.close``
  closes every handle it gave out.
"""

from __future__ import annotations

import abc
import collections
import enum
import logging
import threading
from collections.abc import Callable

_log = logging.getLogger("hfa_bus")

SampleCallback = Callable[[str, bytes], None]
"""``callback(key, payload)`` for data samples."""
LivelinessCallback = Callable[[str, bool], None]
"""``on_change(token_key, alive)`` for liveliness changes."""


class Delivery(enum.Enum):
    """Quality of service of a publication."""

    LOCKSTEP = "lockstep"
    """Reliable and blocking: every sample arrives, the publisher waits if needed."""
    REALTIME = "realtime"
    """Best latency: dropped under congestion, sent express (not batched)."""


class Handle(abc.ABC):
    """Something to close: a subscription, a liveliness token or watcher."""

    @abc.abstractmethod
    def close(self) -> None:
        """Stop it (idempotent)."""

    def __enter__(self) -> Handle:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


POLLED_CAPACITY = 8192
"""Samples a polled subscription keeps between two reads; beyond, the oldest are lost (not
counted: at the bus fuzz test's 20,000 payloads a second that is a 0.4 s stall)."""


class Polled(Handle):
    """A subscription read by polling: ``drain()`` returns the payloads that came since the
    last call, oldest first, at most ``capacity`` of them (the oldest go first). No thread
    is woken per sample, so a loop that has its own tick pays nothing between ticks."""

    @abc.abstractmethod
    def drain(self) -> list[bytes]:
        """The payloads received since the last call, oldest first (never waits)."""


class _QueuedPolled(Polled):
    """``Polled`` over a callback subscription (for buses with no polled delivery)."""

    def __init__(self, bus: Bus, key: str, capacity: int) -> None:
        self._items: collections.deque[bytes] = collections.deque(maxlen=capacity)
        self._handle = bus.subscribe(key, lambda _k, p: self._items.append(p))

    def drain(self) -> list[bytes]:
        out = []
        while True:
            try:
                out.append(self._items.popleft())
            except IndexError:
                return out

    def close(self) -> None:
        self._handle.close()


class Bus(abc.ABC):
    """Publish/subscribe of bytes on key expressions, plus liveliness.

    Parameters of the methods
    -------------------------
    key
        A key expression; subscriptions and watches may use zenoh wildcards
        ``*`` (one chunk) and ``**`` (any number of chunks).
    """

    synchronous = False
    """True when ``publish`` runs the subscribers' callbacks before it returns (in-memory):
    a callback that publishes then nests inside the publisher's call."""

    def __init__(self) -> None:
        self._err_lock = threading.Lock()
        self.callback_errors = 0
        """Exceptions raised by callbacks (logged and swallowed)."""

    @abc.abstractmethod
    def publish(self, key: str, payload: bytes, *, delivery: Delivery | None = None) -> None:
        """Send ``payload`` on ``key`` (``delivery`` defaults to the bus's own)."""

    def has_subscribers(self, key: str) -> bool:
        """Whether anybody subscribes to ``key`` now (a publisher may then skip building a
        sample nobody reads). Buses that cannot tell answer True."""
        return True

    @abc.abstractmethod
    def subscribe(self, key: str, callback: SampleCallback) -> Handle:
        """Call ``callback(key, payload)`` for every sample matching ``key``."""

    def subscribe_polled(self, key: str, capacity: int = POLLED_CAPACITY) -> Polled:
        """Samples on ``key`` kept for ``Polled.drain()`` (the newest ``capacity``)."""
        return _QueuedPolled(self, key, capacity)

    @abc.abstractmethod
    def declare_liveliness(self, token: str) -> Handle:
        """Announce that this participant is alive under ``token`` until closed."""

    @abc.abstractmethod
    def watch_liveliness(self, key: str, on_change: LivelinessCallback) -> Handle:
        """Call ``on_change(token, alive)`` for tokens matching ``key`` (current ones first)."""

    @abc.abstractmethod
    def close(self) -> None:
        """Close every handle and the underlying session (idempotent)."""

    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def _guarded(self, fn: Callable[..., None]) -> Callable[..., None]:
        """Wrap a user callback so that its exceptions are logged and counted, never raised."""

        def call(*args: object) -> None:
            try:
                fn(*args)
            except Exception:  # noqa: BLE001 - the transport thread must survive user bugs
                with self._err_lock:
                    self.callback_errors += 1
                    n = self.callback_errors
                if n <= 10 or n % 1000 == 0:  # rate limit: first ten, then every 1000th
                    _log.exception("hfa_bus: callback %r raised (error #%d)", fn, n)

        return call
