"""The MAVLink connection: the only module that uses ``pymavlink.mavutil`` (sockets, globals).

:func:`connect` opens a URL (``udpin:HOST:PORT`` listens where a vehicle pushes telemetry,
``udpout:HOST:PORT`` sends to a vehicle's port, ``tcp:HOST:PORT`` connects to a server), sends a
GCS heartbeat at 1 Hz (so a vehicle reached by ``udpout`` learns our address), and waits for the
first heartbeat from an autopilot. The target system and component come from that heartbeat.

Everything else in the package talks to a :class:`Link` through five members (``recv``,
``send``, ``clock``, ``target_system``/``target_component``/``autopilot``, ``close``), so the
command logic runs in unit tests against a scripted fake link.
"""

from __future__ import annotations

import os
import time
from collections import deque
from collections.abc import Callable

from gcs_tools.protocol import GCS_COMPONENT, mavlink
from gcs_tools.statustext import TextAssembler

GCS_HEARTBEAT_PERIOD_S = 1.0
_NOT_A_VEHICLE = (mavlink.MAV_TYPE_GCS, mavlink.MAV_TYPE_ONBOARD_CONTROLLER)


class LinkError(Exception):
    """The connection could not be opened or used."""


class NoVehicleError(LinkError):
    """No autopilot heartbeat arrived in time."""


def is_vehicle_heartbeat(msg) -> bool:
    """A HEARTBEAT from an autopilot (not from another ground station or companion)."""
    return (msg.get_type() == "HEARTBEAT" and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID
            and msg.type not in _NOT_A_VEHICLE)


class Link:
    """An open connection to one vehicle (built by :func:`connect`).

    ``signed``: every message sent is signed and only verified messages are received.
    """

    def __init__(self, conn, heartbeat, clock: Callable[[], float] = time.monotonic,
                 signed: bool = False):
        self._conn = conn
        self.signed = signed
        self.clock = clock
        self.heartbeat = heartbeat
        self.target_system = heartbeat.get_srcSystem()
        self.target_component = heartbeat.get_srcComponent()
        self.autopilot = heartbeat.autopilot
        self.source_system = conn.mav.srcSystem
        self.source_component = conn.mav.srcComponent
        self._last_gcs_heartbeat_s = -1e9
        self._texts = TextAssembler()  # a long STATUSTEXT comes in chunks: given whole
        self._ready: deque = deque()

    def send(self, msg) -> None:
        """Send a message built from :data:`gcs_tools.protocol.mavlink` (our ids are stamped)."""
        try:
            self._conn.mav.send(msg)
        except OSError as exc:
            raise LinkError(f"send failed: {exc}") from exc

    def _keepalive(self) -> None:
        now = self.clock()
        if now - self._last_gcs_heartbeat_s >= GCS_HEARTBEAT_PERIOD_S:
            self._last_gcs_heartbeat_s = now
            _send_gcs_heartbeat(self._conn)

    def recv(self, timeout_s: float):
        """The next message from the target system, or None after ``timeout_s`` seconds.

        Keeps our 1 Hz GCS heartbeat going and tracks the vehicle's latest HEARTBEAT. A
        chunked STATUSTEXT comes out as one message with the whole text, once its last
        chunk is in.
        """
        deadline = self.clock() + max(0.0, timeout_s)
        while True:
            self._keepalive()
            if self._ready:
                return self._ready.popleft()
            left = deadline - self.clock()
            if left <= 0:
                return None
            try:
                msg = self._conn.recv_match(blocking=True, timeout=min(left, 0.25))
            except OSError as exc:
                raise LinkError(f"receive failed: {exc}") from exc
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            if self.signed and not msg.get_signed():
                continue  # an unsigned heartbeat (see _unsigned_heartbeat_only): not believed
            if msg.get_srcSystem() != self.target_system:
                continue
            if is_vehicle_heartbeat(msg) and msg.get_srcComponent() == self.target_component:
                self.heartbeat = msg
            self._ready.extend(self._texts.feed(msg, self.clock()))
            if self._ready:
                return self._ready.popleft()

    def close(self) -> None:
        try:
            self._conn.close()
        except OSError:
            pass


def _send_gcs_heartbeat(conn) -> None:
    try:
        conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                mavlink.MAV_STATE_ACTIVE)
    except OSError:
        pass  # udpin before the vehicle spoke: nowhere to send yet


def _unsigned_heartbeat_only(_mav, msg_id: int) -> bool:
    # With a key, pymavlink drops what does not verify unless this says otherwise. A
    # HEARTBEAT is let through (marked unsigned) only so that connect() can tell "the
    # vehicle signs with another key, or not at all" from "no vehicle"; nothing unsigned
    # is acted on.
    return msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT


def connect(url: str, heartbeat_timeout_s: float = 5.0, source_system: int = 255,
            source_component: int = GCS_COMPONENT,
            clock: Callable[[], float] = time.monotonic, *,
            signing_key: bytes | None = None, target_system: int | None = None) -> Link:
    """Open ``url`` and wait for a vehicle heartbeat; LinkError / NoVehicleError otherwise.

    With ``target_system`` only that system's heartbeat counts (a link several vehicles
    share, e.g. a fleet's common GCS port).

    With ``signing_key`` (32 bytes) every message sent is MAVLink 2 signed (pymavlink's
    ``setup_signing``) and only a heartbeat signed with that key counts.
    """
    from pymavlink import mavutil  # here only: it carries global dialect/protocol state

    if signing_key is not None:
        # Signing is MAVLink 2 only, and mavutil replaces its codec object (losing the
        # signing set-up) when it switches to 2 on the first MAVLink 2 frame it hears; so
        # start in 2, the way mavutil itself records the switch.
        os.environ["MAVLINK20"] = "1"
    if not any(url.startswith(p) for p in ("udpin:", "udpout:", "udp:", "tcp:", "tcpin:")):
        raise LinkError(f"unsupported connection {url!r} (use udpin:, udpout: or tcp:)")
    try:
        conn = mavutil.mavlink_connection(url, source_system=source_system,
                                          source_component=source_component,
                                          dialect="ardupilotmega", autoreconnect=False)
    except (OSError, ValueError) as exc:
        raise LinkError(f"cannot open {url}: {exc}") from exc
    signed = signing_key is not None
    if signed:
        conn.setup_signing(signing_key, sign_outgoing=True,
                           allow_unsigned_callback=_unsigned_heartbeat_only)
    deadline = clock() + heartbeat_timeout_s
    last_sent = -1e9
    unverified = 0
    others: set[int] = set()
    try:
        while clock() < deadline:
            if clock() - last_sent >= GCS_HEARTBEAT_PERIOD_S:
                last_sent = clock()
                _send_gcs_heartbeat(conn)
            msg = conn.recv_match(type="HEARTBEAT", blocking=True,
                                  timeout=max(0.01, min(0.25, deadline - clock())))
            if msg is not None and is_vehicle_heartbeat(msg):
                if target_system is not None and msg.get_srcSystem() != target_system:
                    others.add(msg.get_srcSystem())
                    continue
                if signed and not msg.get_signed():
                    unverified += 1
                    continue
                link = Link(conn, msg, clock, signed)
                link._last_gcs_heartbeat_s = last_sent
                return link
    except OSError as exc:
        conn.close()
        raise LinkError(f"{url}: {exc}") from exc
    conn.close()
    if unverified:
        raise NoVehicleError(
            f"{unverified} vehicle heartbeats on {url} in {heartbeat_timeout_s:g} s, none "
            f"signed with this key: is the vehicle set up with the same signing key?")
    if others:
        raise NoVehicleError(
            f"no heartbeat from system {target_system} on {url} within "
            f"{heartbeat_timeout_s:g} s (heard systems {sorted(others)})")
    raise NoVehicleError(f"no vehicle heartbeat on {url} within {heartbeat_timeout_s:g} s")
