"""The pure MAVLink endpoint: bytes in (with a link and a peer), bytes out per link and peer.

No sockets, threads or clocks: the caller passes ``now_s`` (a monotonic wall clock: heartbeats
stay at 1 Hz whatever the simulation does) and delivers the returned :class:`Outgoing` frames.
A *link* is one transport channel with its own codec state, sequence numbers, signing state and
stream schedule: a UDP port (peers = its default GCS address plus whoever sent to it recently)
or one TCP client (a single stream, ``peer=None``).

Robustness: this is the boundary for untrusted input. Parse errors are counted, never raised;
a handler that fails on a well-formed but absurd message is counted and, for commands, answered
with MAV_RESULT_FAILED; a vehicle whose ``snapshot()`` raises keeps the last good snapshot.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from autopilot.mavlink import commands, events, params_protocol, services, signing, telemetry
from autopilot.mavlink.codec import MAVLink, mavlink, new_mavlink, pack, parse
from autopilot.mavlink.commands import CommandProcessor
from autopilot.mavlink.context import Handler, Peer, Request, merge_handlers
from autopilot.mavlink.personality import ARDUPLANE, Personality
from autopilot.mavlink.streams import RATE_PARAMS, StreamSchedule, grid_phase
from autopilot.mavlink.telemetry import Origin, PositionIntegrator, TelemetryContext
from autopilot.mavlink.vehicle import VehicleControl, VehicleSnapshot
from autopilot.parameters import ParameterStore

MAV_COMP_ID_ALL = 0
# STATUSTEXT budget: a flood of bad commands must not become a flood of texts on every link.
STATUSTEXT_PER_S = 10.0
STATUSTEXT_BURST = 30.0

HANDLERS: dict[str, Handler] = merge_handlers(commands.HANDLERS, params_protocol.HANDLERS,
                                              services.HANDLERS)
"""Every message we answer, by name; the handler modules' tables, none registered twice."""
_COMMANDS = frozenset(commands.HANDLERS)  # refused or failed, these are answered with an ack


@dataclass(frozen=True)
class EndpointConfig:
    """Identity and options; ``signing_key`` None means signing off."""

    system_id: int = 1
    component_id: int = mavlink.MAV_COMP_ID_AUTOPILOT1
    origin: Origin = field(default_factory=Origin)
    signing_key: bytes | None = None
    peer_timeout_s: float = 30.0

    def __post_init__(self) -> None:
        if not 1 <= self.system_id <= 254:
            raise ValueError("system id must be 1..254")


@dataclass(frozen=True)
class Outgoing:
    link: str
    peer: Peer
    data: bytes


class _Link:
    def __init__(self, name: str, default_peer: Peer, stream: bool, mav: MAVLink,
                 schedule: StreamSchedule, link_number: int):
        self.name = name
        self.default_peer = default_peer
        self.stream = stream
        self.mav = mav
        self.schedule = schedule
        self.link_number = link_number
        self.parsers: dict[Peer, MAVLink] = {}
        self.peers: dict[Peer, float] = {}
        if stream:
            self.peers[None] = float("inf")
        elif default_peer is not None:
            self.peers[default_peer] = float("inf")


class MavlinkEndpoint:
    """Router core. Construct with the vehicle, the parameters and a config; then
    ``open_link``, feed ``receive``/``tick`` and send what they return. It is the handlers'
    :class:`~autopilot.mavlink.context.HandlerContext`."""

    def __init__(self, vehicle: VehicleControl, params: ParameterStore,
                 config: EndpointConfig | None = None, personality: Personality = ARDUPLANE,
                 unix_time: Callable[[], float] = time.time,
                 traffic_sink: Callable[[bytes], None] | None = None):
        self.vehicle = vehicle
        self.params = params
        self.config = config or EndpointConfig()
        self.personality = personality
        self._unix_time = unix_time
        self._traffic_sink = traffic_sink
        self._links: dict[str, _Link] = {}
        self._link_counter = 0
        self._out: list[Outgoing] = []
        self.commands = CommandProcessor()
        self._position = PositionIntegrator(self.config.origin)
        self._snap = VehicleSnapshot()
        self._snap_fresh = False
        self._prev_snap: VehicleSnapshot | None = None
        self._pending_lock = threading.Lock()
        self._pending_params: set[str] = set()
        self._pending_text: list[tuple[int, str]] = []
        self._rates_changed = False
        self._now_s = 0.0
        self._text_tokens = STATUSTEXT_BURST
        self._text_refill_s = 0.0
        self._text_id = 1  # of the next chunked STATUSTEXT (1..65535)
        self.counters: dict[str, int] = {"rx_msgs": 0, "rx_errors": 0, "tx_frames": 0,
                                         "handler_errors": 0, "unsigned_refused": 0,
                                         "vehicle_errors": 0, "texts_dropped": 0}
        params.add_listener(self._on_param_change)

    # --- links -------------------------------------------------------------------------
    def open_link(self, name: str, now_s: float, default_peer: Peer = None,
                  stream: bool = False) -> None:
        """Add a link. UDP: ``default_peer`` gets telemetry before anyone writes. TCP client:
        ``stream=True`` (one peer)."""
        if name in self._links:
            raise ValueError(f"link {name!r} already open")
        self._link_counter += 1
        mav = new_mavlink(self.config.system_id, self.config.component_id)
        if self.config.signing_key is not None:
            signing.enable(mav, self.config.signing_key, self._link_counter, self._unix_time(),
                           sign_outgoing=True)
        schedule = StreamSchedule(lambda p: float(self.params.get(p)), now_s,
                                  grid_phase(self.config.system_id))
        self._links[name] = _Link(name, default_peer, stream, mav, schedule, self._link_counter)

    def close_link(self, name: str) -> None:
        self._links.pop(name, None)

    def links(self) -> list[str]:
        return list(self._links)

    def peers(self, name: str) -> list[Peer]:
        return list(self._links[name].peers)

    def schedule(self, name: str) -> StreamSchedule:
        return self._links[name].schedule

    # --- thread-safe inputs from the autopilot -------------------------------------------
    def announce(self, text: str, severity: int = mavlink.MAV_SEVERITY_INFO) -> None:
        """Queue a STATUSTEXT to all links (any thread; sent on the next tick)."""
        with self._pending_lock:
            self._pending_text.append((severity, text))

    def queue_param_echo(self, name: str) -> None:
        with self._pending_lock:
            self._pending_params.add(name)

    def _on_param_change(self, name: str, value: float) -> None:
        with self._pending_lock:
            self._pending_params.add(name)
            if name in RATE_PARAMS:
                self._rates_changed = True

    # --- the two entry points -------------------------------------------------------------
    def receive(self, link: str, peer: Peer, data: bytes, now_s: float) -> list[Outgoing]:
        """Parse ``data`` from ``peer`` on ``link`` and answer; returns frames to send."""
        lk = self._links.get(link)
        if lk is None:
            return []
        self._snap_fresh = False
        self._now_s = now_s
        parser = lk.parsers.get(peer)
        if parser is None:
            parser = new_mavlink(self.config.system_id, self.config.component_id)
            if self.config.signing_key is not None:
                signing.enable(parser, self.config.signing_key, lk.link_number,
                               self._unix_time(), sign_outgoing=False)
            lk.parsers[peer] = parser
        msgs, errors = parse(parser, data)
        self.counters["rx_errors"] += errors
        for msg in msgs:
            self.counters["rx_msgs"] += 1
            if self._traffic_sink is not None:
                self._traffic_sink(bytes(msg.get_msgbuf()))
            lk.peers[peer] = max(lk.peers.get(peer, 0.0), now_s)
            req = Request(link, peer, msg.get_srcSystem(), msg.get_srcComponent(), now_s)
            self._dispatch(req, msg)
        self._flush_pending()
        return self._take()

    def tick(self, now_s: float) -> list[Outgoing]:
        """Periodic work: heartbeats, streams, events, echoes, learn progress."""
        self._snap_fresh = False
        self._now_s = now_s
        snap = self.snapshot()
        self._position.update(snap)
        for severity, text in events.changes(self._prev_snap, snap):
            self.statustext(severity, text)
        self._prev_snap = snap
        self.commands.tick(self, now_s)
        self._flush_pending()
        ctx = None
        built: dict[int, list] = {}
        for lk in list(self._links.values()):
            if lk.schedule.heartbeat_due(now_s):
                self._send_link(lk, telemetry.heartbeat(self.personality, snap))
            for s in lk.schedule.due(now_s):
                if s.msg_id not in built:
                    ctx = ctx or self.telemetry_context()
                    m = s.build(ctx)
                    built[s.msg_id] = m if isinstance(m, list) else [m]
                for m in built[s.msg_id]:
                    self._send_link(lk, m)
            self._expire_peers(lk, now_s)
        return self._take()

    def next_due_s(self) -> float:
        """Earliest deadline over all links (for the server's select timeout)."""
        due = [lk.schedule.next_due_s() for lk in self._links.values()]
        return min(due) if due else float("inf")

    # --- services for handlers (the HandlerContext) ------------------------------------
    @property
    def system_id(self) -> int:
        return self.config.system_id

    def snapshot(self, refresh: bool = False) -> VehicleSnapshot:
        if refresh or not self._snap_fresh:
            try:
                snap = self.vehicle.snapshot()
                if isinstance(snap, VehicleSnapshot):
                    self._snap = snap
            except Exception:  # noqa: BLE001 - a faulty core must not stop the heartbeat
                self.counters["vehicle_errors"] += 1
            self._snap_fresh = True
        return self._snap

    def telemetry_context(self) -> TelemetryContext:
        lat, lon = self._position.lat_lon_deg()
        return TelemetryContext(self.snapshot(), lat, lon, self.config.origin, self._unix_time())

    def reply(self, req: Request, msg) -> None:
        lk = self._links.get(req.link)
        if lk is not None:
            self._emit(lk, req.peer, self._pack(lk, msg))

    def ack(self, req: Request, command: int, result: int, progress: int = 0) -> None:
        self.reply(req, mavlink.MAVLink_command_ack_message(
            command, result, progress, 0, req.src_system, req.src_component))

    def broadcast(self, msg) -> None:
        for lk in list(self._links.values()):
            self._send_link(lk, msg)

    def statustext(self, severity: int, text: str) -> None:
        """STATUSTEXT to all links, within a token bucket of 10 messages per second (burst
        30). A text longer than 50 bytes goes out whole in chunks (``telemetry.statustexts``),
        one token each, or not at all (dropped and counted)."""
        now = self._now_s
        self._text_tokens = min(STATUSTEXT_BURST, self._text_tokens
                                + max(0.0, now - self._text_refill_s) * STATUSTEXT_PER_S)
        self._text_refill_s = now
        msgs = telemetry.statustexts(severity, text, self._text_id)
        if self._text_tokens < len(msgs):
            self.counters["texts_dropped"] += 1
            return
        self._text_tokens -= len(msgs)
        if len(msgs) > 1:  # the id is spent; 0 means "not chunked"
            self._text_id = self._text_id % 0xFFFF + 1
        for msg in msgs:
            self.broadcast(msg)

    # --- internals -----------------------------------------------------------------------
    def _send_link(self, lk: _Link, msg) -> None:
        if not lk.peers:
            return
        frame = self._pack(lk, msg)
        for peer in lk.peers:
            self._emit(lk, peer, frame, log=False)
        if self._traffic_sink is not None:
            self._traffic_sink(frame)

    def _pack(self, lk: _Link, msg) -> bytes:
        if self.config.signing_key is not None:
            # pymavlink adds 1 (10 us) per signed frame; keep up with wall time too, or a client
            # that starts signing later than 60 s after us rejects our frames as a stale stream.
            lk.mav.signing.timestamp = max(lk.mav.signing.timestamp,
                                           signing.signing_timestamp(self._unix_time()))
        return pack(lk.mav, msg)

    def _emit(self, lk: _Link, peer: Peer, frame: bytes, log: bool = True) -> None:
        self._out.append(Outgoing(lk.name, None if lk.stream else peer, frame))
        self.counters["tx_frames"] += 1
        if log and self._traffic_sink is not None:
            self._traffic_sink(frame)

    def _take(self) -> list[Outgoing]:
        out, self._out = self._out, []
        return out

    def _expire_peers(self, lk: _Link, now_s: float) -> None:
        stale = [p for p, t in lk.peers.items() if now_s - t > self.config.peer_timeout_s]
        for p in stale:
            del lk.peers[p]
            lk.parsers.pop(p, None)

    def _flush_pending(self) -> None:
        with self._pending_lock:
            names, self._pending_params = self._pending_params, set()
            texts, self._pending_text = self._pending_text, []
            rates_changed, self._rates_changed = self._rates_changed, False
        if rates_changed:
            for lk in self._links.values():
                lk.schedule.refresh_defaults()
        for name in sorted(names, key=self.params.index):
            self.broadcast(params_protocol.param_value(self.params, name))
        for severity, text in texts:
            self.statustext(severity, text)

    def _addressed_to_us(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", MAV_COMP_ID_ALL)
        return ts in (0, self.config.system_id) and tc in (MAV_COMP_ID_ALL,
                                                           self.config.component_id)

    def _dispatch(self, req: Request, msg) -> None:
        mtype = msg.get_type()
        handler = HANDLERS.get(mtype)
        if handler is None:
            return
        if mtype not in ("TIMESYNC", "PING") and not self._addressed_to_us(msg):
            return
        if self.config.signing_key is not None and not msg.get_signed():
            self.counters["unsigned_refused"] += 1
            if mtype in _COMMANDS:
                self.ack(req, msg.command, mavlink.MAV_RESULT_DENIED)
            return
        try:
            handler(self, req, msg)
        except Exception:  # noqa: BLE001 - one bad message must not take the link down
            self.counters["handler_errors"] += 1
            if mtype in _COMMANDS:
                self.ack(req, msg.command, mavlink.MAV_RESULT_FAILED)
