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

import time
from collections.abc import Callable

from gcs_tools.protocol import GCS_COMPONENT, mavlink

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
    """An open connection to one vehicle (built by :func:`connect`)."""

    def __init__(self, conn, heartbeat, clock: Callable[[], float] = time.monotonic):
        self._conn = conn
        self.clock = clock
        self.heartbeat = heartbeat
        self.target_system = heartbeat.get_srcSystem()
        self.target_component = heartbeat.get_srcComponent()
        self.autopilot = heartbeat.autopilot
        self.source_system = conn.mav.srcSystem
        self.source_component = conn.mav.srcComponent
        self._last_gcs_heartbeat_s = -1e9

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

        Keeps our 1 Hz GCS heartbeat going and tracks the vehicle's latest HEARTBEAT.
        """
        deadline = self.clock() + max(0.0, timeout_s)
        while True:
            self._keepalive()
            left = deadline - self.clock()
            if left <= 0:
                return None
            try:
                msg = self._conn.recv_match(blocking=True, timeout=min(left, 0.25))
            except OSError as exc:
                raise LinkError(f"receive failed: {exc}") from exc
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            if msg.get_srcSystem() != self.target_system:
                continue
            if is_vehicle_heartbeat(msg) and msg.get_srcComponent() == self.target_component:
                self.heartbeat = msg
            return msg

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


def connect(url: str, heartbeat_timeout_s: float = 5.0, source_system: int = 255,
            source_component: int = GCS_COMPONENT,
            clock: Callable[[], float] = time.monotonic) -> Link:
    """Open ``url`` and wait for a vehicle heartbeat; LinkError / NoVehicleError otherwise."""
    from pymavlink import mavutil  # here only: it carries global dialect/protocol state

    if not any(url.startswith(p) for p in ("udpin:", "udpout:", "udp:", "tcp:", "tcpin:")):
        raise LinkError(f"unsupported connection {url!r} (use udpin:, udpout: or tcp:)")
    try:
        conn = mavutil.mavlink_connection(url, source_system=source_system,
                                          source_component=source_component,
                                          dialect="ardupilotmega", autoreconnect=False)
    except (OSError, ValueError) as exc:
        raise LinkError(f"cannot open {url}: {exc}") from exc
    deadline = clock() + heartbeat_timeout_s
    last_sent = -1e9
    try:
        while clock() < deadline:
            if clock() - last_sent >= GCS_HEARTBEAT_PERIOD_S:
                last_sent = clock()
                _send_gcs_heartbeat(conn)
            msg = conn.recv_match(type="HEARTBEAT", blocking=True,
                                  timeout=max(0.01, min(0.25, deadline - clock())))
            if msg is not None and is_vehicle_heartbeat(msg):
                link = Link(conn, msg, clock)
                link._last_gcs_heartbeat_s = last_sent
                return link
    except OSError as exc:
        conn.close()
        raise LinkError(f"{url}: {exc}") from exc
    conn.close()
    raise NoVehicleError(f"no vehicle heartbeat on {url} within {heartbeat_timeout_s:g} s")
