"""The Zenoh implementation of :class:`~hfa_bus.transport.Bus` (eclipse-zenoh 1.10.2).

Defaults chosen for a simulator on one machine (see ``zenoh-notes.md``):

- peer mode, no multicast scouting, no listener unless asked (zenoh's own
  default would listen on ``tcp/[::]:0``, i.e. on every interface);
- ``transport/link/tx/lease`` 1000 ms, so a frozen peer's liveliness token
  disappears after about a second instead of ten;
- connect/listen retry back-off capped at 500 ms, so a restarted router is found
  again within about half a second instead of up to 7 s;
- publishers: ``Delivery.LOCKSTEP`` = reliable + blocking congestion control,
  ``Delivery.REALTIME`` = drop + express.
- zenoh's receive runtime on one worker thread (``ZENOH_RUNTIME``, unless the environment
  sets it): a plant or autopilot has one link, and the default two workers both woke for
  every message (fleet of 10: 11 % less CPU per vehicle, and the router's, issue 13).

A client-mode session opened before its router is up fails at once, and a
peer given only ``connect`` endpoints connects in the background: use
:func:`open_with_retry` to wait for the first case.
"""

from __future__ import annotations

import json
import logging
import os
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import zenoh

from hfa_bus.messages import LIVELINESS_LEASE_MS
from hfa_bus.transport import (
    POLLED_CAPACITY,
    Bus,
    Delivery,
    Handle,
    LivelinessCallback,
    Polled,
    SampleCallback,
)

_log = logging.getLogger("hfa_bus")

DEFAULT_RUNTIME = "(rx: (worker_threads: 1))"
"""``ZENOH_RUNTIME`` unless the environment sets it (zenoh reads it when its runtime starts,
at the process's first session)."""

MODES = ("peer", "client", "router")
DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
"""Where the router listens (and peers meet) unless told otherwise."""


class BusOpenError(RuntimeError):
    """The zenoh session could not be opened (bad config, or no router within the timeout)."""


@dataclass(frozen=True)
class ZenohConfig:
    """How to open a zenoh session; validated at construction.

    Parameters
    ----------
    mode
        ``peer`` (default), ``client`` (needs ``connect``) or ``router``.
    connect, listen
        Zenoh endpoints such as ``tcp/127.0.0.1:7447``. Two peers meet when one
        listens on an endpoint the other connects to; clients connect to a router.
    lease_ms
        Link lease; a silent (frozen) peer is declared gone after this long.
    retry_max_ms
        Upper bound of the connect/listen retry back-off.
    """

    mode: str = "peer"
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    lease_ms: int = LIVELINESS_LEASE_MS
    retry_max_ms: int = 500

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"zenoh mode must be one of {MODES}, got {self.mode!r}")
        object.__setattr__(self, "connect", tuple(self.connect))
        object.__setattr__(self, "listen", tuple(self.listen))
        for ep in self.connect + self.listen:
            if not isinstance(ep, str) or "/" not in ep:
                raise ValueError(f"bad zenoh endpoint {ep!r} (expected e.g. {DEFAULT_ENDPOINT})")
        if self.mode == "client" and not self.connect:
            raise ValueError("client mode needs at least one connect endpoint")
        if not 100 <= self.lease_ms <= 60_000:
            raise ValueError(f"lease_ms must be in [100, 60000], got {self.lease_ms}")
        if not 10 <= self.retry_max_ms <= 60_000:
            raise ValueError(f"retry_max_ms must be in [10, 60000], got {self.retry_max_ms}")

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None) -> ZenohConfig:
        """Read ``HFA_ZENOH_MODE``, ``HFA_ZENOH_CONNECT``, ``HFA_ZENOH_LISTEN`` (comma lists).

        Unset variables keep the defaults (peer, no endpoints).
        """
        env = os.environ if env is None else env

        def endpoints(name: str) -> tuple[str, ...]:
            return tuple(e.strip() for e in env.get(name, "").split(",") if e.strip())

        return cls(mode=env.get("HFA_ZENOH_MODE", "peer").strip() or "peer",
                   connect=endpoints("HFA_ZENOH_CONNECT"), listen=endpoints("HFA_ZENOH_LISTEN"))

    def to_zenoh(self) -> zenoh.Config:
        """The equivalent ``zenoh.Config``."""
        conf = zenoh.Config()
        retry = {"period_init_ms": min(100, self.retry_max_ms),
                 "period_max_ms": self.retry_max_ms, "period_increase_factor": 2}
        settings = {
            "mode": self.mode,
            "connect/endpoints": list(self.connect),
            "listen/endpoints": list(self.listen),
            "connect/retry": retry,
            "listen/retry": retry,
            "scouting/multicast/enabled": False,
            "transport/link/tx/lease": self.lease_ms,
        }
        for key, value in settings.items():
            conf.insert_json5(key, json.dumps(value))
        return conf


class _ZHandle(Handle):
    def __init__(self, bus: ZenohBus, obj: object) -> None:
        self._bus, self._obj = bus, obj
        self._closed = False

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self._obj.undeclare()  # type: ignore[attr-defined]
        except Exception as exc:  # noqa: BLE001 - closing after the session died is fine
            _log.debug("hfa_bus: undeclare failed: %r", exc)
        self._bus._forget(self)


class _ZPolled(Polled):
    def __init__(self, handle: Handle, sub: zenoh.Subscriber) -> None:
        self._handle, self._sub = handle, sub

    def drain(self) -> list[bytes]:
        out = []
        try:
            while (sample := self._sub.try_recv()) is not None:
                out.append(sample.payload.to_bytes())
        except zenoh.ZError:  # undeclared (closed bus): nothing more will come
            pass
        return out

    def close(self) -> None:
        self._handle.close()


class ZenohBus(Bus):
    """A :class:`Bus` over one zenoh session (it owns and closes the session).

    Parameters
    ----------
    session
        An open ``zenoh.Session`` (see :meth:`open` and :func:`open_with_retry`).
    delivery
        Default quality of service of :meth:`publish`.
    """

    def __init__(self, session: zenoh.Session, *, delivery: Delivery = Delivery.LOCKSTEP) -> None:
        super().__init__()
        self.session = session
        self.delivery = delivery
        self._lock = threading.Lock()
        self._publishers: dict[tuple[str, Delivery], zenoh.Publisher] = {}
        self._handles: list[_ZHandle] = []
        self._closed = False

    @classmethod
    def open(cls, config: ZenohConfig, *, delivery: Delivery = Delivery.LOCKSTEP) -> ZenohBus:
        """Open a session now (raises :class:`BusOpenError` if zenoh refuses)."""
        try:
            os.environ.setdefault("ZENOH_RUNTIME", DEFAULT_RUNTIME)
            session = zenoh.open(config.to_zenoh())
        except zenoh.ZError as exc:
            raise BusOpenError(f"zenoh open failed ({config.mode}, connect={list(config.connect)}"
                               f", listen={list(config.listen)}): {exc}") from exc
        return cls(session, delivery=delivery)

    def _publisher(self, key: str, delivery: Delivery) -> zenoh.Publisher:
        pub = self._publishers.get((key, delivery))  # the per-step path: no lock once made
        if pub is not None:
            return pub
        with self._lock:
            pub = self._publishers.get((key, delivery))
            if pub is None:
                if delivery is Delivery.LOCKSTEP:
                    pub = self.session.declare_publisher(
                        key, congestion_control=zenoh.CongestionControl.BLOCK, express=True,
                        reliability=zenoh.Reliability.RELIABLE)
                else:
                    pub = self.session.declare_publisher(
                        key, congestion_control=zenoh.CongestionControl.DROP, express=True,
                        reliability=zenoh.Reliability.BEST_EFFORT)
                self._publishers[(key, delivery)] = pub
            return pub

    def publish(self, key: str, payload: bytes, *, delivery: Delivery | None = None) -> None:
        if self._closed:
            raise RuntimeError("bus is closed")
        self._publisher(key, delivery or self.delivery).put(payload)

    def has_subscribers(self, key: str) -> bool:
        """From the (lockstep) publisher's matching status: local and remote subscribers."""
        if self._closed:
            return False
        try:
            return bool(self._publisher(key, self.delivery).matching_status.matching)
        except zenoh.ZError:
            return True

    def subscribe(self, key: str, callback: SampleCallback) -> Handle:
        guarded = self._guarded(callback)
        if "*" not in key:  # an exact key: every sample is on it (saves ~2 us per sample)
            def on_sample(sample: zenoh.Sample) -> None:
                guarded(key, sample.payload.to_bytes())
        else:
            def on_sample(sample: zenoh.Sample) -> None:
                guarded(str(sample.key_expr), sample.payload.to_bytes())

        return self._keep(self.session.declare_subscriber(key, on_sample))

    def subscribe_polled(self, key: str, capacity: int = POLLED_CAPACITY) -> Polled:
        """Zenoh's ring channel, read with ``try_recv`` (0.2 us when empty): the plant's
        commands cost no callback thread's wake-up per step (6 % of a vehicle, issue 13)."""
        sub = self.session.declare_subscriber(key, zenoh.handlers.RingChannel(capacity))
        return _ZPolled(self._keep(sub), sub)

    def declare_liveliness(self, token: str) -> Handle:
        return self._keep(self.session.liveliness().declare_token(token))

    def watch_liveliness(self, key: str, on_change: LivelinessCallback) -> Handle:
        guarded = self._guarded(on_change)

        def on_sample(sample: zenoh.Sample) -> None:
            guarded(str(sample.key_expr), sample.kind != zenoh.SampleKind.DELETE)

        return self._keep(self.session.liveliness().declare_subscriber(key, on_sample,
                                                                       history=True))

    def _keep(self, obj: object) -> Handle:
        h = _ZHandle(self, obj)
        with self._lock:
            self._handles.append(h)
        return h

    def _forget(self, h: _ZHandle) -> None:
        with self._lock:
            if h in self._handles:
                self._handles.remove(h)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        with self._lock:
            handles, self._handles = list(self._handles), []
            pubs, self._publishers = list(self._publishers.values()), {}
        for h in reversed(handles):
            h.close()
        for p in pubs:
            try:
                p.undeclare()
            except Exception as exc:  # noqa: BLE001
                _log.debug("hfa_bus: publisher undeclare failed: %r", exc)
        self.session.close()


def open_with_retry(config: ZenohConfig, timeout_s: float, *,
                    delivery: Delivery = Delivery.LOCKSTEP, retry_interval_s: float = 0.1,
                    clock: Callable[[], float] = time.monotonic,
                    sleep: Callable[[float], None] = time.sleep,
                    should_stop: Callable[[], bool] = lambda: False) -> ZenohBus:
    """Open a :class:`ZenohBus`, retrying for up to ``timeout_s`` (client before its router)
    or until ``should_stop()`` (a stop signal while waiting for the router).

    Raises
    ------
    BusOpenError
        Still failing after ``timeout_s`` (the last zenoh error is chained), or stopped.
    """
    deadline = clock() + timeout_s
    while True:
        try:
            return ZenohBus.open(config, delivery=delivery)
        except BusOpenError as exc:
            if should_stop():
                raise BusOpenError(f"stopped while waiting for the bus: {exc}") from exc
            if clock() + retry_interval_s > deadline:
                raise BusOpenError(f"gave up after {timeout_s:g} s: {exc}") from exc
        sleep(retry_interval_s)
