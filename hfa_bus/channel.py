"""Typed helpers over any :class:`~hfa_bus.transport.Bus`: publish and receive messages.

- :func:`publish_message` encodes a message and publishes it on its key.
- :func:`subscribe_messages` decodes each sample (bad payloads are dropped,
  counted and logged by a :class:`~hfa_bus.codec.DropCounter`) and calls back
  with the message.
- :class:`MessageQueue` is the lockstep pattern: the callback pushes decoded
  messages into a ``queue.SimpleQueue`` and the service loop waits with
  ``get(timeout=...)``.
"""

from __future__ import annotations

import queue
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from hfa_bus.codec import DropCounter, encode
from hfa_bus.keys import Keys
from hfa_bus.transport import POLLED_CAPACITY, Bus, Delivery, Handle

M = TypeVar("M")


def publish_message(bus: Bus, keys: Keys, msg: Any, *, delivery: Delivery | None = None) -> None:
    """Encode ``msg`` and publish it on ``keys.topic(msg)``."""
    bus.publish(keys.topic(msg), encode(msg), delivery=delivery)


def subscribe_messages(bus: Bus, key: str, cls: type[M], on_message: Callable[[M], None],
                       drops: DropCounter | None = None) -> Handle:
    """Call ``on_message(msg)`` for every valid ``cls`` message on ``key``.

    Payloads that do not decode as ``cls`` are counted in ``drops`` (a new
    :class:`DropCounter` named after the key if not given) and never reach
    ``on_message``.
    """
    counter = drops if drops is not None else DropCounter(key)

    def on_sample(_key: str, payload: bytes) -> None:
        msg = counter.decode(payload, cls)
        if msg is not None:
            on_message(msg)

    return bus.subscribe(key, on_sample)


class MessageQueue(Generic[M]):
    """Decoded ``cls`` messages from ``key``, queued for a waiting loop.

    >>> q = MessageQueue(bus, keys.actuator_cmd, ActuatorCommand)   # doctest: +SKIP
    >>> cmd = q.get(timeout=0.5)            # None if nothing arrived in 0.5 s

    Attributes
    ----------
    drops
        The :class:`DropCounter` of rejected payloads.
    """

    def __init__(self, bus: Bus, key: str, cls: type[M], drops: DropCounter | None = None) -> None:
        self.drops = drops if drops is not None else DropCounter(key)
        self._queue: queue.SimpleQueue[M] = queue.SimpleQueue()
        self._handle = subscribe_messages(bus, key, cls, self._queue.put, self.drops)

    def get(self, timeout: float | None = None) -> M | None:
        """The oldest queued message, waiting up to ``timeout`` s (``None`` if none came)."""
        try:
            return self._queue.get(timeout=timeout)
        except queue.Empty:
            return None

    def drain(self) -> list[M]:
        """Every queued message, oldest first, without waiting."""
        out: list[M] = []
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                return out

    def latest(self) -> M | None:
        """The newest queued message (older ones discarded), or ``None``: for real-time loops."""
        items = self.drain()
        return items[-1] if items else None

    def close(self) -> None:
        """Stop receiving."""
        self._handle.close()

    def __enter__(self) -> MessageQueue[M]:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


class PolledMessages(Generic[M]):
    """Decoded ``cls`` messages from ``key`` for a loop with its own tick (real time): read
    with ``drain()`` once per tick, no thread woken per message (``Bus.subscribe_polled``).
    """

    def __init__(self, bus: Bus, key: str, cls: type[M], drops: DropCounter | None = None,
                 capacity: int = POLLED_CAPACITY) -> None:
        self.drops = drops if drops is not None else DropCounter(key)
        self._cls = cls
        self._polled = bus.subscribe_polled(key, capacity)

    def drain(self) -> list[M]:
        """Every message since the last call, oldest first (bad payloads counted, dropped)."""
        out = []
        for payload in self._polled.drain():
            msg = self.drops.decode(payload, self._cls)
            if msg is not None:
                out.append(msg)
        return out

    def close(self) -> None:
        self._polled.close()
