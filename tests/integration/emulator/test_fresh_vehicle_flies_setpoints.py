"""Issue 11: a vehicle that flies from the first second (``python -m autopilot sitl``, what
``make run`` starts, real time, fresh state, no learning at all).

DO_CHANGE_SPEED to 22.23 m/s (+1.5 m/s) from a pymavlink script is ACCEPTED and followed to
within 0.1 m/s within 30 s; MAVProxy's ``setspeed`` and MAVSDK's ``set_current_speed`` the
same; a setpoint outside the airframe's envelope (AS_MIN..AS_MAX) is DENIED with the limits
in its reason and changes nothing.
"""

from __future__ import annotations

import time

import pytest
from pymavlink import mavutil

from hfa_harness.system import Process, free_tcp_port, wait_for

from ..mavlink.conftest import run_mavsdk_client
from ..mavlink.mavproxy_session import MavproxySession
from .test_emulator_with_real_clients import _ack, _param, _setpoint_m_s, _stop

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]
INSTANCE = 232  # no port shared with any other test instance (N+1, N+10, N+11, N+29/30/40)
GCS2_PORT = 14551 + INSTANCE
API_PORT = 14540 + INSTANCE
TCP_PORT = 5760 + 10 * INSTANCE
FOLLOW_S = 30.0
BAND_M_S = 0.1


def _followed_after(m, target_m_s: float, timeout_s: float = FOLLOW_S + 5.0) -> float:
    """Seconds until VFR_HUD airspeed is within 0.1 m/s of ``target_m_s`` and stays so
    for 3 s (bounded by ``timeout_s``)."""
    t0 = time.monotonic()
    inside_since = None
    while time.monotonic() - t0 < timeout_s:
        hud = m.recv_match(type="VFR_HUD", blocking=True, timeout=1.0)
        if hud is None:
            continue
        now = time.monotonic()
        if abs(hud.airspeed - target_m_s) <= BAND_M_S:
            inside_since = now if inside_since is None else inside_since
            if now - inside_since >= 3.0:
                return inside_since - t0
        else:
            inside_since = None
    raise AssertionError(f"airspeed not within {BAND_M_S} m/s of {target_m_s} m/s in "
                         f"{timeout_s} s")


def test_a_fresh_emulator_follows_speed_changes_from_three_clients_before_any_learning(
        tmp_path):
    sitl = Process("sitl", ["-m", "autopilot", "sitl", "--instance", str(INSTANCE),
                            "--zenoh-port", str(free_tcp_port()), "--state-dir",
                            str(tmp_path / "state")], tmp_path)
    tcp = None
    try:
        wait_for(lambda: "tcp   listening" in sitl.log(), 60, "the emulator's MAVLink links")
        tcp = mavutil.mavlink_connection(f"tcp:127.0.0.1:{TCP_PORT}", source_system=250)
        assert tcp.wait_heartbeat(timeout=15) is not None
        assert _param(tcp, "IRL_K_VALID") == 0  # nothing learned: the factory gain flies

        ack = _ack(tcp, mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 22.23, -1)
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
        took = _followed_after(tcp, 22.23)
        print(f"pymavlink DO_CHANGE_SPEED 22.23 m/s: within 0.1 m/s after {took:.1f} s")
        assert took <= FOLLOW_S

        for bad in (19.0, 25.0):  # outside 20.73..22.5 m/s
            ack = _ack(tcp, mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, bad, -1)
            assert ack.result == mavutil.mavlink.MAV_RESULT_DENIED, bad
        assert _setpoint_m_s(tcp) == pytest.approx(22.23, abs=1e-4)

        mp = MavproxySession(f"udpin:127.0.0.1:{GCS2_PORT}", str(tmp_path))
        try:
            assert mp.wait_for("online system", 20) is not None, mp.output()
            mp.send("setspeed 21.3")
            assert mp.wait_for("DO_CHANGE_SPEED: ACCEPTED", 10) is not None, mp.output()
            took = _followed_after(tcp, 21.3)
            print(f"MAVProxy setspeed 21.3: within 0.1 m/s after {took:.1f} s")
            assert took <= FOLLOW_S
        finally:
            mp.close()

        r = run_mavsdk_client(API_PORT, speed_m_s=22.0, hold_s=FOLLOW_S)
        print("MAVSDK:", r)
        assert r["set_speed_ok"], r
        assert abs(r["airspeed_after_m_s"] - 22.0) <= BAND_M_S, r
        assert _param(tcp, "IRL_K_VALID") == 0
        log = sitl.log()
        assert "departed" not in log and "holding trim" not in log, log[-4000:]
    finally:
        if tcp is not None:
            tcp.close()
        _stop(sitl)
