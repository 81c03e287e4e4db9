"""An in-memory :class:`~hfa_bus.transport.Bus` for unit tests: deterministic, no threads.

Participants of one :class:`MemoryNetwork` see each other's samples and
liveliness tokens::

    net = MemoryNetwork()              # synchronous: publish() delivers before returning
    plant, autopilot = net.bus(), net.bus()

    net = MemoryNetwork(queued=True)   # queued: nothing moves until net.pump()

Delivery order is the publication order, then subscription order. Closing a
participant's bus removes its tokens (watchers see ``alive=False``), which is
how a test simulates a crashed peer.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable

from hfa_bus.transport import Bus, Delivery, Handle, LivelinessCallback, SampleCallback


def key_matches(pattern: str, key: str) -> bool:
    """Whether the concrete ``key`` matches ``pattern`` with zenoh wildcards.

    ``*`` matches exactly one chunk, ``**`` any number (including zero); neither
    matches a verbatim chunk (one starting with ``@``), as in zenoh.
    Sub-chunk wildcards (``$*``) are not supported (``ValueError``).
    """
    if "$" in pattern:
        raise ValueError(f"sub-chunk wildcards are not supported: {pattern!r}")
    return _match(pattern.split("/"), key.split("/"))


def _check_pattern(pattern: str) -> None:
    """Refuse patterns this bus cannot match (at subscription time, not at first sample)."""
    if "$" in pattern or not pattern or any(not chunk for chunk in pattern.split("/")):
        raise ValueError(f"unsupported key expression {pattern!r}")


def _match(pat: list[str], key: list[str]) -> bool:
    if not pat:
        return not key
    head = pat[0]
    if head == "**":
        # zero chunks, or swallow one non-verbatim chunk and try again
        return _match(pat[1:], key) or (bool(key) and not key[0].startswith("@")
                                        and _match(pat, key[1:]))
    if not key:
        return False
    if head == "*":
        return not key[0].startswith("@") and _match(pat[1:], key[1:])
    return head == key[0] and _match(pat[1:], key[1:])


class _Sub(Handle):
    def __init__(self, owner: MemoryBus, pattern: str, callback: Callable[..., None],
                 registry: list[_Sub]) -> None:
        self.owner, self.pattern, self.callback = owner, pattern, callback
        self._registry = registry
        self.closed = False

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            with self.owner.network._lock:
                self._registry.remove(self)


class _Token(Handle):
    def __init__(self, owner: MemoryBus, key: str) -> None:
        self.owner, self.key = owner, key
        self.closed = False

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.owner.network._token_gone(self)


class MemoryNetwork:
    """The shared medium of a set of :class:`MemoryBus` participants.

    Parameters
    ----------
    queued
        False: ``publish`` calls matching callbacks before it returns.
        True: deliveries wait in a FIFO until :meth:`pump`.
    """

    def __init__(self, *, queued: bool = False) -> None:
        self.queued = queued
        self._lock = threading.RLock()
        self._subs: list[_Sub] = []
        self._watches: list[_Sub] = []
        self._tokens: list[_Token] = []
        self._queue: deque[tuple[_Sub, tuple[object, ...]]] = deque()
        self.published: int = 0
        """Samples published so far (all participants)."""

    def bus(self, *, delivery: Delivery = Delivery.LOCKSTEP) -> MemoryBus:
        """A new participant."""
        return MemoryBus(self, delivery=delivery)

    @property
    def pending(self) -> int:
        """Deliveries waiting for :meth:`pump` (always 0 when not queued)."""
        return len(self._queue)

    def pump(self, max_deliveries: int | None = None) -> int:
        """Deliver queued samples in FIFO order (also those queued meanwhile); return the count."""
        done = 0
        while self._queue and (max_deliveries is None or done < max_deliveries):
            sub, args = self._queue.popleft()
            if not sub.closed:
                sub.callback(*args)
                done += 1
        return done

    def alive_tokens(self) -> list[str]:
        """Keys of the tokens currently declared."""
        with self._lock:
            return [t.key for t in self._tokens]

    # -- internals used by MemoryBus ---------------------------------------
    def _deliver(self, sub: _Sub, *args: object) -> None:
        if self.queued:
            self._queue.append((sub, args))
        else:
            sub.callback(*args)

    def _publish(self, key: str, payload: bytes) -> None:
        with self._lock:
            self.published += 1
            targets = [s for s in self._subs if key_matches(s.pattern, key)]
        for s in targets:
            self._deliver(s, key, payload)

    def _token_new(self, token: _Token) -> None:
        with self._lock:
            self._tokens.append(token)
            targets = [w for w in self._watches if key_matches(w.pattern, token.key)]
        for w in targets:
            self._deliver(w, token.key, True)

    def _token_gone(self, token: _Token) -> None:
        with self._lock:
            self._tokens.remove(token)
            still = any(t.key == token.key for t in self._tokens)
            targets = [] if still else [w for w in self._watches
                                        if key_matches(w.pattern, token.key)]
        for w in targets:
            self._deliver(w, token.key, False)


class MemoryBus(Bus):
    """One participant on a :class:`MemoryNetwork` (create it with ``network.bus()``)."""

    synchronous = True

    def __init__(self, network: MemoryNetwork | None = None, *,
                 delivery: Delivery = Delivery.LOCKSTEP) -> None:
        super().__init__()
        self.network = network if network is not None else MemoryNetwork()
        self.delivery = delivery
        self._handles: list[Handle] = []
        self.closed = False

    def _check_open(self) -> None:
        if self.closed:
            raise RuntimeError("bus is closed")

    def publish(self, key: str, payload: bytes, *, delivery: Delivery | None = None) -> None:
        self._check_open()
        self.network._publish(key, bytes(payload))

    def has_subscribers(self, key: str) -> bool:
        with self.network._lock:
            return any(key_matches(sub.pattern, key) for sub in self.network._subs)

    def subscribe(self, key: str, callback: SampleCallback) -> Handle:
        self._check_open()
        _check_pattern(key)
        sub = _Sub(self, key, self._guarded(callback), self.network._subs)
        with self.network._lock:
            self.network._subs.append(sub)
        self._handles.append(sub)
        return sub

    def declare_liveliness(self, token: str) -> Handle:
        self._check_open()
        tok = _Token(self, token)
        self._handles.append(tok)
        self.network._token_new(tok)
        return tok

    def watch_liveliness(self, key: str, on_change: LivelinessCallback) -> Handle:
        self._check_open()
        _check_pattern(key)
        watch = _Sub(self, key, self._guarded(on_change), self.network._watches)
        with self.network._lock:
            self.network._watches.append(watch)
            current = sorted({t.key for t in self.network._tokens if key_matches(key, t.key)})
        self._handles.append(watch)
        for token_key in current:
            self.network._deliver(watch, token_key, True)
        return watch

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        for h in reversed(self._handles):
            h.close()
        self._handles.clear()
