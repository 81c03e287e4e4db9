"""Which telemetry messages each link gets and when: stream definitions and a per-link scheduler.

Each stream's default rate comes from a ``TEL_*_HZ`` parameter. Per link, SET_MESSAGE_INTERVAL
sets an explicit interval that later REQUEST_DATA_STREAM calls leave alone (ArduPilot lets
REQUEST_DATA_STREAM override it, a known user complaint); ``0`` restores the default.
Deadlines advance by whole intervals (``next += interval``) so rates do not drift with loop
jitter; a link that falls more than one interval behind restarts from ``now``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from autopilot.mavlink import telemetry as tm
from autopilot.mavlink.codec import mavlink

MIN_INTERVAL_S = 0.01  # 100 Hz cap per message and link
HEARTBEAT_INTERVAL_S = 1.0


@dataclass(frozen=True)
class StreamDef:
    name: str
    msg_id: int
    rate_param: str | None  # None: off by default (sent on request or after SET_MESSAGE_INTERVAL)
    groups: tuple[int, ...]  # legacy MAV_DATA_STREAM groups that include it
    build: Callable[[tm.TelemetryContext], object]  # message or list of messages


_D = mavlink
STREAMS: tuple[StreamDef, ...] = (
    StreamDef("SYS_STATUS", _D.MAVLINK_MSG_ID_SYS_STATUS, "TEL_SYS_HZ",
              (_D.MAV_DATA_STREAM_EXTENDED_STATUS,), tm.sys_status),
    StreamDef("GPS_RAW_INT", _D.MAVLINK_MSG_ID_GPS_RAW_INT, "TEL_GPS_HZ",
              (_D.MAV_DATA_STREAM_EXTENDED_STATUS,), tm.gps_raw_int),
    StreamDef("EXTENDED_SYS_STATE", _D.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, "TEL_EXT_HZ",
              (_D.MAV_DATA_STREAM_EXTENDED_STATUS,), tm.extended_sys_state),
    StreamDef("GLOBAL_POSITION_INT", _D.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, "TEL_POS_HZ",
              (_D.MAV_DATA_STREAM_POSITION,), tm.global_position_int),
    StreamDef("ATTITUDE", _D.MAVLINK_MSG_ID_ATTITUDE, "TEL_ATT_HZ",
              (_D.MAV_DATA_STREAM_EXTRA1,), tm.attitude),
    StreamDef("VFR_HUD", _D.MAVLINK_MSG_ID_VFR_HUD, "TEL_HUD_HZ",
              (_D.MAV_DATA_STREAM_EXTRA2,), tm.vfr_hud),
    StreamDef("SYSTEM_TIME", _D.MAVLINK_MSG_ID_SYSTEM_TIME, "TEL_TIME_HZ",
              (_D.MAV_DATA_STREAM_EXTRA3,), tm.system_time),
    StreamDef("NAMED_VALUE_FLOAT", _D.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, "TEL_NVF_HZ",
              (_D.MAV_DATA_STREAM_EXTRA3,), tm.named_values),
    StreamDef("HOME_POSITION", _D.MAVLINK_MSG_ID_HOME_POSITION, None, (), tm.home_position),
)
STREAMS_BY_ID = {s.msg_id: s for s in STREAMS}
# Messages REQUEST_MESSAGE can produce besides the streams (built by the endpoint).
RATE_PARAMS = {s.rate_param for s in STREAMS if s.rate_param}


def interval_from_hz(rate_hz: float) -> float | None:
    """1/rate in seconds, capped at 100 Hz; 0 or less means off (None)."""
    if not rate_hz > 0:
        return None
    return max(MIN_INTERVAL_S, 1.0 / rate_hz)


COALESCE_S = 0.002
"""A stream or heartbeat due within this much of now goes out now: the timer's slack, so
that a wake-up a moment early does not leave its messages to a wake-up of their own. The
deadlines themselves coincide because they sit on their intervals' grids (``on_grid``)."""


GOLDEN = 0.6180339887498949


def grid_phase(system_id: int) -> float:
    """This vehicle's grid offset in [0, 1) s: vehicles side by side (a fleet) spread their
    MAVLink wake-ups over the interval instead of all waking at the same instant (one grid
    for all of them put ten autopilots' telemetry on the same instants: the fleet's control
    steps then came up to 49 ms apart). Golden-ratio steps: a fleet of ten (system ids 1,
    3, ..., 29) falls at least 3 ms apart on the 10 Hz grid."""
    return (system_id * GOLDEN) % 1.0


def on_grid(t_s: float, interval_s: float, phase_s: float = 0.0) -> float:
    """The first point of the grid ``phase_s + k * interval_s`` at or after ``t_s``.

    Every deadline of a vehicle sits on its interval's grid, whichever link it belongs to
    and whenever the link opened: the 4 Hz streams then leave with the 10 Hz ones at 0.5 s,
    the heartbeat with both on the second, and the links' messages together. With
    deadlines counted from each link's opening, and gathered only within 25 ms, the MAVLink
    thread woke 36 times a second for the default streams on two links; on the grid, 12
    (issue 13)."""
    k = math.ceil((t_s - phase_s) / interval_s - 1e-9)
    return phase_s + k * interval_s


def _next_on_grid(deadline_s: float, now_s: float, interval_s: float, phase_s: float) -> float:
    """The deadline after one just served: the grid point after it (one interval on when it
    was on the grid, 0.5 to 1.5 intervals when it was not: a stream asked for at once), so
    rates are exact; one that fell more than an interval behind restarts on the grid after
    now."""
    nxt = on_grid(deadline_s + 0.5 * interval_s, interval_s, phase_s)
    return nxt if nxt > now_s - interval_s else on_grid(now_s + interval_s, interval_s, phase_s)


class StreamSchedule:
    """The per-link schedule: interval and next deadline per stream, plus the heartbeat.

    A new link's heartbeat and streams start at their next grid points (``on_grid``): within
    a second, as from any autopilot heartbeating at 1 Hz; a stream asked for by
    SET_MESSAGE_INTERVAL or REQUEST_DATA_STREAM goes out at once, then on its grid."""

    def __init__(self, default_rate_hz: Callable[[str], float], now_s: float,
                 phase_s: float = 0.0):
        self._default_rate_hz = default_rate_hz
        self.phase_s = phase_s
        """The vehicle's grid offset (``grid_phase``): the same for all its links."""
        self._interval: dict[int, float | None] = {}
        self._explicit: set[int] = set()
        self._next: dict[int, float] = {}
        self.next_heartbeat_s = on_grid(now_s, HEARTBEAT_INTERVAL_S, phase_s)
        for s in STREAMS:
            interval = self._interval[s.msg_id] = self._default(s)
            self._next[s.msg_id] = now_s if interval is None else on_grid(now_s, interval,
                                                                          phase_s)

    def _default(self, s: StreamDef) -> float | None:
        return interval_from_hz(self._default_rate_hz(s.rate_param)) if s.rate_param else None

    def interval_s(self, msg_id: int) -> float | None:
        return self._interval.get(msg_id)

    def set_interval(self, msg_id: int, interval_us: float, now_s: float) -> bool:
        """SET_MESSAGE_INTERVAL semantics: -1 off, 0 default, else microseconds."""
        s = STREAMS_BY_ID.get(msg_id)
        if s is None:
            return False
        if interval_us == 0:
            self._explicit.discard(msg_id)
            self._interval[msg_id] = self._default(s)
        else:
            self._explicit.add(msg_id)
            self._interval[msg_id] = (None if interval_us < 0
                                      else max(MIN_INTERVAL_S, interval_us * 1e-6))
        self._next[msg_id] = now_s
        return True

    def request_data_stream(self, stream_id: int, rate_hz: float, start: bool,
                            now_s: float) -> None:
        """Legacy REQUEST_DATA_STREAM: change the group's streams not set explicitly."""
        for s in STREAMS:
            if s.msg_id in self._explicit or not s.groups:
                continue
            if stream_id == mavlink.MAV_DATA_STREAM_ALL or stream_id in s.groups:
                self._interval[s.msg_id] = interval_from_hz(rate_hz) if start else None
                self._next[s.msg_id] = now_s

    def refresh_defaults(self) -> None:
        """Re-read default rates (after a TEL_*_HZ parameter change)."""
        for s in STREAMS:
            if s.msg_id not in self._explicit:
                self._interval[s.msg_id] = self._default(s)

    def due(self, now_s: float) -> list[StreamDef]:
        out = []
        for s in STREAMS:
            interval = self._interval[s.msg_id]
            if interval is None or now_s + COALESCE_S < self._next[s.msg_id]:
                continue
            out.append(s)
            self._next[s.msg_id] = _next_on_grid(self._next[s.msg_id], now_s, interval,
                                                 self.phase_s)
        return out

    def heartbeat_due(self, now_s: float) -> bool:
        # Once a second exactly (peers time links by it), on every stream's grid too.
        if now_s + COALESCE_S < self.next_heartbeat_s:
            return False
        self.next_heartbeat_s = _next_on_grid(self.next_heartbeat_s, now_s,
                                              HEARTBEAT_INTERVAL_S, self.phase_s)
        return True

    def next_due_s(self) -> float:
        streams = [self._next[m] for m, i in self._interval.items() if i is not None]
        return min([self.next_heartbeat_s, *streams])  # every stream may be off
