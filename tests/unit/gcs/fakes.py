"""A scripted, clock-free stand-in for gcs_tools.link.Link (no sockets, no sleeps).

``FakeLink(responder)``: every message the tools send goes to ``responder(msg, link)``, which
returns ``[(delay_s, reply), ...]`` to deliver later on the fake clock. ``recv(timeout)`` hands
out the next due reply, advancing the clock to it, or advances by ``timeout`` and returns None.
Messages are real pymavlink dialect objects, so the tools' field access is exercised.
"""

from __future__ import annotations

import heapq
import itertools

from pymavlink.dialects.v20 import ardupilotmega as mavlink

VEHICLE_SYSID = 1
GCS_SYSID = 255
GCS_COMPID = 190


_VEHICLE_CODEC = mavlink.MAVLink(None, srcSystem=VEHICLE_SYSID, srcComponent=1)


def wire(msg):
    """``msg`` as received: packed by the vehicle (system 1, component 1) and parsed back, so
    it has a real header, sequence number and raw bytes (``get_msgbuf``)."""
    data = msg.pack(_VEHICLE_CODEC)
    _VEHICLE_CODEC.seq = (_VEHICLE_CODEC.seq + 1) % 256
    return mavlink.MAVLink(None).parse_buffer(bytes(data))[0]


def heartbeat(custom_mode: int = 15, autopilot: int = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA):
    return wire(mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_FIXED_WING, autopilot,
        mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED,
        custom_mode, mavlink.MAV_STATE_ACTIVE, 3))


def ack(command: int, result: int, progress: int = 0, target=(GCS_SYSID, GCS_COMPID)):
    return wire(mavlink.MAVLink_command_ack_message(command, result, progress, 0, *target))


def statustext(text: str, severity: int = mavlink.MAV_SEVERITY_WARNING):
    return wire(mavlink.MAVLink_statustext_message(severity, text.encode()))


def named(name: str, value: float):
    return wire(mavlink.MAVLink_named_value_float_message(0, name.encode(), value))


def param_value(name: str, value: float, index: int = 0, count: int = 1,
                ptype: int = mavlink.MAV_PARAM_TYPE_REAL32):
    return wire(mavlink.MAVLink_param_value_message(name.encode(), value, ptype, count,
                                                    index))


class FakeLink:
    def __init__(self, responder=None, autopilot: int = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA):
        self.now = 0.0
        self.sent: list = []
        self.responder = responder or (lambda msg, link: [])
        self._queue: list = []
        self._seq = itertools.count()
        self.heartbeat = heartbeat(autopilot=autopilot)
        self.target_system = VEHICLE_SYSID
        self.target_component = 1
        self.autopilot = autopilot
        self.source_system = GCS_SYSID
        self.source_component = GCS_COMPID
        self.closed = False

    def clock(self) -> float:
        return self.now

    def push(self, delay_s: float, msg) -> None:
        heapq.heappush(self._queue, (self.now + delay_s, next(self._seq), msg))

    def send(self, msg) -> None:
        self.sent.append(msg)
        for delay_s, reply in self.responder(msg, self):
            self.push(delay_s, reply)

    def recv(self, timeout_s: float):
        timeout_s = max(0.0, timeout_s)
        if self._queue and self._queue[0][0] <= self.now + timeout_s:
            t, _, msg = heapq.heappop(self._queue)
            self.now = max(self.now, t)
            return msg
        self.now += timeout_s if timeout_s > 0 else 1e-3
        return None

    def close(self) -> None:
        self.closed = True

    def sent_of(self, kind: str) -> list:
        return [m for m in self.sent if m.get_type() == kind]


def connect_to(link: FakeLink):
    """A ``connect`` replacement for the commands' ``main(argv, connect=...)``."""
    calls = []

    def connect(url, heartbeat_timeout_s, source_system, signing_key=None):
        calls.append(url)
        connect.keys.append(signing_key)
        return link

    connect.calls = calls
    connect.keys = []
    return connect


def never_connect(url, heartbeat_timeout_s, source_system, signing_key=None):
    raise AssertionError("bad input must be rejected before connecting")
