"""Outgoing telemetry messages built from a VehicleSnapshot: pure functions, one per message.

Position: the longitudinal model has no horizontal position, so :class:`PositionIntegrator`
integrates north/east from airspeed and heading (no wind: ground speed = airspeed) over the
snapshot's ``time_boot_ms`` and maps it to latitude/longitude on a flat earth around a
configurable :class:`Origin`:  lat = lat0 + n / R,  lon = lon0 + e / (R cos lat0).
Altitude is the plant's h (AMSL); relative altitude is h minus the origin's ground altitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.mavlink.codec import (
    NAMED_VALUE_MAX_CHARS,
    STATUSTEXT_MAX_BYTES,
    STATUSTEXT_MAX_CHUNKS,
    clamp_int,
    finite,
    mavlink,
)
from autopilot.mavlink.personality import Personality
from autopilot.mavlink.vehicle import VehicleSnapshot

EARTH_RADIUS_M = 6_378_137.0
INT32_MAX = 2**31 - 1
INT32_MIN = -(2**31)


@dataclass(frozen=True)
class Origin:
    """Home / position origin. Default: ArduPilot SITL's CMAC field (ground 584 m AMSL)."""

    lat_deg: float = -35.363262
    lon_deg: float = 149.165237
    ground_alt_m: float = 584.0

    def __post_init__(self) -> None:
        if not (-90 < self.lat_deg < 90 and -180 <= self.lon_deg <= 180
                and math.isfinite(self.ground_alt_m)):
            raise ValueError(f"invalid origin {self}")


class PositionIntegrator:
    """North/east position (m) from airspeed and heading, advanced by snapshot time."""

    MAX_STEP_S = 1.0  # a pause or a jump in boot time is not flown through

    def __init__(self, origin: Origin):
        self.origin = origin
        self.north_m = 0.0
        self.east_m = 0.0
        self._last_ms: int | None = None

    def update(self, snap: VehicleSnapshot) -> None:
        if self._last_ms is not None:
            dt = (snap.time_boot_ms - self._last_ms) / 1000.0
            if 0.0 < dt <= self.MAX_STEP_S:
                v = finite(snap.airspeed_m_s)
                psi = finite(snap.heading_rad)
                self.north_m += v * math.cos(psi) * dt
                self.east_m += v * math.sin(psi) * dt
        self._last_ms = snap.time_boot_ms

    def lat_lon_deg(self) -> tuple[float, float]:
        lat0 = math.radians(self.origin.lat_deg)
        lat = self.origin.lat_deg + math.degrees(self.north_m / EARTH_RADIUS_M)
        lon = self.origin.lon_deg + math.degrees(self.east_m / (EARTH_RADIUS_M * math.cos(lat0)))
        return lat, (lon + 180.0) % 360.0 - 180.0


@dataclass(frozen=True)
class TelemetryContext:
    snap: VehicleSnapshot
    lat_deg: float
    lon_deg: float
    origin: Origin
    unix_time_s: float


def _e7(deg: float) -> int:
    return clamp_int(deg * 1e7, INT32_MIN, INT32_MAX)


def _mm(m: float) -> int:
    return clamp_int(m * 1000.0, INT32_MIN, INT32_MAX)


def _boot_ms(snap: VehicleSnapshot) -> int:
    return clamp_int(snap.time_boot_ms, 0, 2**32 - 1)


def _heading_deg(snap: VehicleSnapshot) -> float:
    return math.degrees(finite(snap.heading_rad)) % 360.0


def heartbeat(p: Personality, snap: VehicleSnapshot) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_heartbeat_message(
        p.vehicle_type, p.autopilot, p.base_mode(snap), p.custom_mode(snap.mode),
        p.system_status(snap), 3)


_SENSORS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
            | mavlink.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
            | mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
            | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
            | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
            | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | mavlink.MAV_SYS_STATUS_AHRS)
_GEOFENCE = mavlink.MAV_SYS_STATUS_GEOFENCE
_PREARM = mavlink.MAV_SYS_STATUS_PREARM_CHECK


def sys_status_bits(snap: VehicleSnapshot) -> tuple[int, int, int]:
    """(present, enabled, health). GEOFENCE is always healthy (there is no fence to breach);
    sensors are healthy while the plant link is up; PREARM_CHECK also needs no failsafe."""
    present = _SENSORS | _GEOFENCE | _PREARM
    health = _GEOFENCE
    if snap.plant_connected:
        health |= _SENSORS
        if not snap.failsafe:
            health |= _PREARM
    return present, present, health


def sys_status(ctx: TelemetryContext) -> mavlink.MAVLink_message:
    present, enabled, health = sys_status_bits(ctx.snap)
    return mavlink.MAVLink_sys_status_message(
        present, enabled, health, 100, 12600, -1, -1, 0, 0, 0, 0, 0, 0)


def vfr_hud(ctx: TelemetryContext) -> mavlink.MAVLink_message:
    s = ctx.snap
    return mavlink.MAVLink_vfr_hud_message(
        finite(s.airspeed_m_s), finite(s.airspeed_m_s), clamp_int(_heading_deg(s), 0, 359),
        clamp_int(100.0 * s.throttle_fraction, 0, 100), finite(s.altitude_m),
        finite(s.climb_rate_m_s))


def attitude(ctx: TelemetryContext) -> mavlink.MAVLink_message:
    s = ctx.snap
    yaw = math.atan2(math.sin(finite(s.heading_rad)), math.cos(finite(s.heading_rad)))
    return mavlink.MAVLink_attitude_message(
        _boot_ms(s), 0.0, finite(s.pitch_rad), yaw, 0.0, finite(s.pitch_rate_rad_s), 0.0)


def global_position_int(ctx: TelemetryContext) -> mavlink.MAVLink_message:
    s = ctx.snap
    v = finite(s.airspeed_m_s)
    psi = finite(s.heading_rad)
    return mavlink.MAVLink_global_position_int_message(
        _boot_ms(s), _e7(ctx.lat_deg), _e7(ctx.lon_deg), _mm(s.altitude_m),
        _mm(finite(s.altitude_m) - ctx.origin.ground_alt_m),
        clamp_int(100 * v * math.cos(psi), -32768, 32767),
        clamp_int(100 * v * math.sin(psi), -32768, 32767),
        clamp_int(-100 * finite(s.climb_rate_m_s), -32768, 32767),
        clamp_int(100 * _heading_deg(s), 0, 35999))


def gps_raw_int(ctx: TelemetryContext) -> mavlink.MAVLink_message:
    s = ctx.snap
    fix = mavlink.GPS_FIX_TYPE_3D_FIX if s.plant_connected else mavlink.GPS_FIX_TYPE_NO_FIX
    return mavlink.MAVLink_gps_raw_int_message(
        int(finite(ctx.unix_time_s) * 1e6), fix, _e7(ctx.lat_deg), _e7(ctx.lon_deg),
        _mm(s.altitude_m), 80, 120, clamp_int(100 * s.airspeed_m_s, 0, 65534),
        clamp_int(100 * _heading_deg(s), 0, 35999), 14)


def system_time(ctx: TelemetryContext) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_system_time_message(
        max(0, int(finite(ctx.unix_time_s) * 1e6)), _boot_ms(ctx.snap))


def extended_sys_state(ctx: TelemetryContext) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_extended_sys_state_message(
        mavlink.MAV_VTOL_STATE_UNDEFINED, mavlink.MAV_LANDED_STATE_IN_AIR)


def home_position(ctx: TelemetryContext) -> mavlink.MAVLink_message:
    o = ctx.origin
    return mavlink.MAVLink_home_position_message(
        _e7(o.lat_deg), _e7(o.lon_deg), _mm(o.ground_alt_m), 0.0, 0.0, 0.0,
        [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, int(finite(ctx.unix_time_s) * 1e6))


# NAMED_VALUE_FLOAT names (<= 10 chars) and what they carry.
NAMED_VALUES = (
    ("AS_SP", "airspeed setpoint, m/s"),
    ("AS_ERR", "tracking error setpoint - airspeed, m/s"),
    ("LRN_PROG", "learning progress 0..1"),
    ("LRN_PHASE", "learning phase (IRL_STATUS numbering)"),
    ("K_VALID", "1 when a learned gain is present"),
)
assert all(len(n) <= NAMED_VALUE_MAX_CHARS for n, _ in NAMED_VALUES)


def named_values(ctx: TelemetryContext) -> list[mavlink.MAVLink_message]:
    s = ctx.snap
    values = (s.airspeed_setpoint_m_s, s.tracking_error_m_s, s.learning_progress,
              float(s.learning_phase), 1.0 if s.learned_gain_present else 0.0)
    return [mavlink.MAVLink_named_value_float_message(_boot_ms(s), name.encode(), float(v))
            for (name, _), v in zip(NAMED_VALUES, values, strict=True)]


def statustexts(severity: int, text: str, text_id: int) -> list[mavlink.MAVLink_message]:
    """``text`` as STATUSTEXT: one message (``id`` 0) when it fits in 50 bytes, else
    MAVLink 2 chunks of 50 bytes sharing ``text_id`` (1..65535) with ``chunk_seq`` 0, 1,
    ..., at most ``STATUSTEXT_MAX_CHUNKS`` (cut beyond). The receiver knows the last chunk
    by the NUL that ends its text; a last chunk of exactly 50 bytes has none, so an empty
    chunk follows it. QGroundControl and MAVSDK join the chunks; a client that ignores the
    two fields (or a MAVLink 1 link, which drops them) shows the text's first 50 bytes
    first, as before, then the rest. ASCII only (pymavlink and most GCSs decode it so)."""
    data = text.encode("ascii", "replace")
    if len(data) <= STATUSTEXT_MAX_BYTES:
        return [mavlink.MAVLink_statustext_message(severity, data)]
    if not 0 < text_id <= 0xFFFF:
        raise ValueError(f"STATUSTEXT id {text_id} outside 1..65535")
    data = data[:STATUSTEXT_MAX_BYTES * STATUSTEXT_MAX_CHUNKS]
    parts = [data[i:i + STATUSTEXT_MAX_BYTES]
             for i in range(0, len(data), STATUSTEXT_MAX_BYTES)]
    if len(parts[-1]) == STATUSTEXT_MAX_BYTES:
        parts.append(b"")
    return [mavlink.MAVLink_statustext_message(severity, part, id=text_id, chunk_seq=seq)
            for seq, part in enumerate(parts)]
