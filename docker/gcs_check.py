"""The compose test service's ground-station check: a small pymavlink script.

Connects to the autopilot's MAVLink TCP server, and passes (exit 0) when, within
``HFA_GCS_TIMEOUT_S`` wall seconds:

1. a HEARTBEAT from an autopilot component (id 1) of a fixed-wing vehicle says
   MAV_STATE_ACTIVE (the autopilot is flying the plant over zenoh);
2. VFR_HUD reports a finite airspeed in (5, 100) m/s;
3. MAV_CMD_DO_CHANGE_SPEED (p1 = 0 airspeed, p2 = setpoint, p3 = -1 no throttle
   change) is acknowledged MAV_RESULT_ACCEPTED; the default setpoint is -2, "back to
   the cruise default" (before learning, the autopilot accepts only the trim speed);
4. an out-of-bounds setpoint (``HFA_GCS_BAD_SETPOINT``, 1000 m/s) is DENIED.

Anything else prints one ``gcs check FAILED: ...`` line and exits 1.
Configuration (environment): ``HFA_GCS_URL`` (pymavlink URL, default
``tcp:autopilot:5760``), ``HFA_GCS_TIMEOUT_S`` (60), ``HFA_GCS_SETPOINT`` (m/s, or -2
for the cruise default: the default).
"""

from __future__ import annotations

import math
import os
import sys
import time

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

AUTOPILOT_COMPONENT = mavlink.MAV_COMP_ID_AUTOPILOT1
SPEED_CRUISE = -2.0
"""DO_CHANGE_SPEED p2 meaning "back to the cruise default"."""


class CheckFailed(Exception):
    """One failed step, with the reason."""


def connect(url: str, deadline: float):
    """A pymavlink connection, retried until ``deadline`` (the autopilot may start later)."""
    last = None
    while time.monotonic() < deadline:
        try:
            return mavutil.mavlink_connection(url, source_system=255, source_component=190,
                                              autoreconnect=True)
        except OSError as exc:  # connection refused: server not up yet
            last = exc
            time.sleep(0.5)
    raise CheckFailed(f"cannot connect to {url}: {last}")


STATUSTEXTS: list[str] = []
"""Every STATUSTEXT seen (the autopilot explains refusals there); shown on failure."""


def wait_for(conn, deadline: float, what: str, accept):
    """The first message for which ``accept(msg)`` is true, before ``deadline``."""
    while (left := deadline - time.monotonic()) > 0:
        msg = conn.recv_match(blocking=True, timeout=min(left, 1.0))
        if msg is None or msg.get_type() == "BAD_DATA":
            continue
        if msg.get_type() == "STATUSTEXT":
            STATUSTEXTS.append(msg.text)
        if accept(msg):
            return msg
    raise CheckFailed(f"timed out waiting for {what}")


def change_speed(conn, target_system: int, speed_m_s: float, deadline: float) -> int:
    """Send DO_CHANGE_SPEED (resent every second until acked); the ack's result."""
    cmd = mavlink.MAV_CMD_DO_CHANGE_SPEED
    while time.monotonic() < deadline:
        conn.mav.command_long_send(target_system, AUTOPILOT_COMPONENT, cmd, 0,
                                   0, speed_m_s, -1, 0, 0, 0, 0)
        try:
            ack = wait_for(conn, min(deadline, time.monotonic() + 1.0), "COMMAND_ACK",
                           lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd)
            return ack.result
        except CheckFailed:
            continue
    raise CheckFailed(f"no COMMAND_ACK for DO_CHANGE_SPEED {speed_m_s:g} m/s")


def run(url: str, timeout_s: float, setpoint_m_s: float, bad_setpoint_m_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    conn = connect(url, deadline)
    hb = wait_for(conn, deadline, "an ACTIVE fixed-wing autopilot HEARTBEAT", lambda m: (
        m.get_type() == "HEARTBEAT" and m.get_srcComponent() == AUTOPILOT_COMPONENT
        and m.type == mavlink.MAV_TYPE_FIXED_WING
        and m.system_status == mavlink.MAV_STATE_ACTIVE))
    system = hb.get_srcSystem()
    hud = wait_for(conn, deadline, "VFR_HUD with a plausible airspeed", lambda m: (
        m.get_type() == "VFR_HUD" and math.isfinite(m.airspeed) and 5.0 < m.airspeed < 100.0))
    result = change_speed(conn, system, setpoint_m_s, deadline)
    if result != mavlink.MAV_RESULT_ACCEPTED:
        raise CheckFailed(f"DO_CHANGE_SPEED {setpoint_m_s:g} m/s answered {result}, "
                          f"expected ACCEPTED ({mavlink.MAV_RESULT_ACCEPTED}); "
                          f"STATUSTEXT: {STATUSTEXTS[-3:]}")
    bad = change_speed(conn, system, bad_setpoint_m_s, deadline)
    if bad != mavlink.MAV_RESULT_DENIED:
        raise CheckFailed(f"DO_CHANGE_SPEED {bad_setpoint_m_s:g} m/s answered {bad}, "
                          f"expected DENIED ({mavlink.MAV_RESULT_DENIED})")
    conn.close()
    wanted = "cruise" if setpoint_m_s == SPEED_CRUISE else f"{setpoint_m_s:g} m/s"
    return (f"system {system} ACTIVE, airspeed {hud.airspeed:.2f} m/s, setpoint "
            f"{wanted} accepted, {bad_setpoint_m_s:g} m/s denied")


def main() -> int:
    env = os.environ.get
    try:
        url = env("HFA_GCS_URL", "tcp:autopilot:5760")
        timeout_s = float(env("HFA_GCS_TIMEOUT_S", "60"))
        setpoint = float(env("HFA_GCS_SETPOINT", str(SPEED_CRUISE)))
        bad_setpoint = float(env("HFA_GCS_BAD_SETPOINT", "1000"))
    except ValueError as exc:
        print(f"gcs check: error: {exc}", file=sys.stderr)
        return 2
    try:
        summary = run(url, timeout_s, setpoint, bad_setpoint)
    except CheckFailed as exc:
        print(f"gcs check FAILED: {exc}", flush=True)
        return 1
    print(f"gcs check passed: {summary}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
