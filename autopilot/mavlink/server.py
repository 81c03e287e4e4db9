"""MavlinkServer: the sockets and the loop around a MavlinkEndpoint (the only I/O here).

One thread runs a ``select`` loop over the UDP sockets, the TCP listener and its clients; the
timeout is the endpoint's next deadline, so streams are sent on time without busy waiting.
The endpoint is used from this thread only; the vehicle must be thread-safe.
"""

from __future__ import annotations

import errno
import select
import socket
import threading
import time
from collections.abc import Callable

from autopilot.mavlink.endpoint import EndpointConfig, MavlinkEndpoint, Outgoing
from autopilot.mavlink.links import LinkPlan
from autopilot.mavlink.personality import ARDUPLANE, Personality
from autopilot.mavlink.tlog import TlogWriter
from autopilot.mavlink.vehicle import VehicleControl
from autopilot.parameters import ParameterStore

MAX_TCP_BACKLOG_BYTES = 1 << 20  # a client that does not read 1 MiB is dropped
MAX_WAIT_S = 0.05


class MavlinkServer:
    """Own the sockets of a :class:`LinkPlan` and serve a :class:`MavlinkEndpoint`.

    Parameters
    ----------
    vehicle, params : the autopilot core (thread-safe VehicleControl) and its ParameterStore.
    plan : LinkPlan, default ``LinkPlan.for_instance(0)``.
    clock : monotonic seconds for scheduling (default ``time.monotonic``; heartbeats are on it).
    unix_time : wall time for SYSTEM_TIME, signing and the tlog (default ``time.time``).
    signing_key : 32-byte key to require signed commands, or None.
    tlog_path : write all traffic there, or None.
    """

    def __init__(self, vehicle: VehicleControl, params: ParameterStore,
                 plan: LinkPlan | None = None, clock: Callable[[], float] = time.monotonic,
                 unix_time: Callable[[], float] = time.time, signing_key: bytes | None = None,
                 tlog_path: str | None = None, personality: Personality = ARDUPLANE,
                 config: EndpointConfig | None = None):
        self.plan = plan or LinkPlan.for_instance(0)
        self.clock = clock
        self.tlog = TlogWriter(tlog_path, unix_time) if tlog_path else None
        config = config or EndpointConfig(system_id=self.plan.system_id,
                                          signing_key=signing_key)
        self.endpoint = MavlinkEndpoint(vehicle, params, config, personality, unix_time,
                                        self.tlog.write if self.tlog else None)
        self._udp: dict[str, socket.socket] = {}
        self._tcp_listener: socket.socket | None = None
        self._tcp: dict[str, tuple[socket.socket, bytearray]] = {}
        self._tcp_count = 0
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._wake_r, self._wake_w = socket.socketpair()
        self.loop_errors = 0

    # --- lifecycle ---------------------------------------------------------------------
    def start(self) -> None:
        """Bind every socket (raises OSError if a port is taken) and start the loop thread."""
        now = self.clock()
        try:
            for u in self.plan.udp:
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
                try:
                    s.bind((self.plan.host, u.bind_port))
                except OSError:
                    if not u.bind_optional:
                        s.close()
                        raise
                    s.bind((self.plan.host, 0))
                s.setblocking(False)
                self._udp[u.name] = s
                self.endpoint.open_link(u.name, now, (self.plan.host, u.peer_port))
            if self.plan.tcp_port is not None:
                t = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                t.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                t.bind((self.plan.host, self.plan.tcp_port))
                t.listen(8)
                t.setblocking(False)
                self._tcp_listener = t
        except OSError:
            self._close_sockets()
            raise
        self._thread = threading.Thread(target=self._run, name="mavlink-server", daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass
        if self._thread is not None:
            self._thread.join(timeout_s)
        self._close_sockets()
        if self.tlog:
            self.tlog.close()

    def udp_port(self, link: str) -> int:
        """The local port a UDP link is bound to (gcs2 may be ephemeral)."""
        return self._udp[link].getsockname()[1]

    def describe(self) -> str:
        """The link plan with the ports actually bound (gcs2 may be ephemeral)."""
        lines = [f"system id {self.plan.system_id}"]
        for u in self.plan.udp:
            local = self.udp_port(u.name) if u.name in self._udp else u.bind_port
            lines.append(f"  {u.name:5s} udp {self.plan.host}:{local} -> {self.plan.host}:"
                         f"{u.peer_port}")
        if self.plan.tcp_port is not None:
            lines.append(f"  tcp   listening on {self.plan.host}:{self.plan.tcp_port}")
        return "\n".join(lines)

    def __enter__(self) -> MavlinkServer:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # --- loop --------------------------------------------------------------------------
    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self._once()
            except Exception:  # noqa: BLE001 - the loop must outlive any single failure
                self.loop_errors += 1
                time.sleep(0.01)

    def _once(self) -> None:
        now = self.clock()
        self._deliver(self.endpoint.tick(now))
        wait = min(MAX_WAIT_S, max(0.0, self.endpoint.next_due_s() - self.clock()))
        readers = [self._wake_r, *self._udp.values(), *(c for c, _ in self._tcp.values())]
        if self._tcp_listener is not None:
            readers.append(self._tcp_listener)
        writers = [c for c, buf in self._tcp.values() if buf]
        ready, writable, _ = select.select(readers, writers, [], wait)
        for s in ready:
            if s is self._wake_r:
                self._wake_r.recv(64)
            elif s is self._tcp_listener:
                self._accept()
            else:
                self._read(s)
        for s in writable:
            self._flush_tcp(s)

    def _read(self, s: socket.socket) -> None:
        for name, u in self._udp.items():
            if u is s:
                for _ in range(64):  # drain, bounded
                    try:
                        data, addr = s.recvfrom(65535)
                    except (BlockingIOError, InterruptedError):
                        return
                    except OSError:  # e.g. ECONNREFUSED echoed from an earlier send
                        return
                    self._deliver(self.endpoint.receive(name, addr[:2], data, self.clock()))
                return
        for name, (c, _) in list(self._tcp.items()):
            if c is s:
                try:
                    data = c.recv(65536)
                except (BlockingIOError, InterruptedError):
                    return
                except OSError:
                    data = b""
                if not data:
                    self._drop_tcp(name)
                    return
                self._deliver(self.endpoint.receive(name, None, data, self.clock()))
                return

    def _accept(self) -> None:
        assert self._tcp_listener is not None
        try:
            c, _ = self._tcp_listener.accept()
        except OSError:
            return
        c.setblocking(False)
        c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._tcp_count += 1
        name = f"tcp{self._tcp_count}"
        self._tcp[name] = (c, bytearray())
        self.endpoint.open_link(name, self.clock(), stream=True)

    def _drop_tcp(self, name: str) -> None:
        c, _ = self._tcp.pop(name, (None, None))
        self.endpoint.close_link(name)
        if c is not None:
            c.close()

    def _deliver(self, out: list[Outgoing]) -> None:
        for o in out:
            u = self._udp.get(o.link)
            if u is not None:
                try:
                    u.sendto(o.data, o.peer)
                except OSError as exc:  # nobody listening, buffer full: UDP may drop
                    if exc.errno not in (errno.ECONNREFUSED, errno.EAGAIN, errno.ENOBUFS):
                        self.loop_errors += 1
                continue
            entry = self._tcp.get(o.link)
            if entry is not None:
                entry[1].extend(o.data)
        for name, (c, _) in list(self._tcp.items()):
            self._flush_tcp(c, name)

    def _flush_tcp(self, c: socket.socket, name: str | None = None) -> None:
        if name is None:
            name = next((n for n, (s, _) in self._tcp.items() if s is c), None)
            if name is None:
                return
        buf = self._tcp[name][1]
        if not buf:
            return
        try:
            sent = c.send(buf)
            del buf[:sent]
        except (BlockingIOError, InterruptedError):
            pass
        except OSError:
            self._drop_tcp(name)
            return
        if len(buf) > MAX_TCP_BACKLOG_BYTES:
            self._drop_tcp(name)

    def _close_sockets(self) -> None:
        for s in self._udp.values():
            s.close()
        self._udp.clear()
        for name in list(self._tcp):
            self._drop_tcp(name)
        if self._tcp_listener is not None:
            self._tcp_listener.close()
            self._tcp_listener = None
        for s in (self._wake_r, self._wake_w):
            try:
                s.close()
            except OSError:
                pass
