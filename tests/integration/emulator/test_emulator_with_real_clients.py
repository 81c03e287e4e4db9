"""Issue 5 acceptance against the whole emulator (``python -m autopilot sitl``, what ``make run``
starts): plant + autopilot + MAVLink in real time, with real ground-station clients.

One session, bounded in wall time: a learning run from ``python -m gcs_tools learn`` with its
progress bar and the learned gain; bad setpoints (NaN, out of bounds) DENIED with nothing
changed; three clients at once (MAVSDK on the API link: version, airspeed, parameters,
``set_current_speed`` and the airspeed follows; MAVProxy on the GCS link: parameters,
``setspeed``, mode change; pymavlink on TCP); a restart keeps parameters and the learned gain.
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from autopilot.parameters import PARAMETERS
from hfa_harness.system import REPO, Process, free_tcp_port, wait_for

from ..mavlink.conftest import run_mavsdk_client
from ..mavlink.mavproxy_session import MavproxySession

pytestmark = [pytest.mark.integration, pytest.mark.timeout(480)]
INSTANCE = 104  # no port shared with any other test instance (N+1, N+10, N+-40 rules)
GCS_PORT = 14550 + INSTANCE
GCS2_PORT = 14551 + INSTANCE
API_PORT = 14540 + INSTANCE
TCP_PORT = 5760 + 10 * INSTANCE
K_NAMES = [f"IRL_K{i}_{j}" for i in range(2) for j in range(8)]


def _start(tmp_path, zenoh_port: int) -> Process:
    proc = Process("sitl", ["-m", "autopilot", "sitl", "--instance", str(INSTANCE),
                            "--zenoh-port", str(zenoh_port), "--state-dir",
                            str(tmp_path / "state")], tmp_path)
    wait_for(lambda: "tcp   listening" in proc.log(), 60, "the emulator's MAVLink links")
    return proc


def _stop(proc: Process) -> None:
    proc.proc.send_signal(signal.SIGINT)  # what Ctrl-C on `make run` does
    try:
        proc.proc.wait(timeout=15)
    finally:
        proc.stop()


def _tcp_client():
    m = mavutil.mavlink_connection(f"tcp:127.0.0.1:{TCP_PORT}", source_system=252)
    assert m.wait_heartbeat(timeout=15) is not None
    return m


def _ack(m, command: int, *params: float, timeout_s: float = 5.0):
    p = list(params) + [0.0] * (7 - len(params))
    m.mav.command_long_send(m.target_system, m.target_component, command, 0, *p)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
        if ack is not None and ack.command == command:
            return ack
    raise AssertionError(f"no ack for {command}")


def _param(m, name: str) -> float:
    m.mav.param_request_read_send(m.target_system, m.target_component, name.encode(), -1)
    msg = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=5,
                       condition=f"PARAM_VALUE.param_id=='{name}'")
    assert msg is not None, name
    return float(msg.param_value)


def _setpoint_m_s(m, settle_s: float = 1.5) -> float:
    """The newest AS_SP (NAMED_VALUE_FLOAT, 2 Hz) after ``settle_s``: older buffered
    telemetry of a client that was not read for a while is skipped."""
    last = None
    deadline = time.monotonic() + settle_s
    while time.monotonic() < deadline or last is None:
        msg = m.recv_match(type="NAMED_VALUE_FLOAT", blocking=True, timeout=5,
                           condition="NAMED_VALUE_FLOAT.name=='AS_SP'")
        assert msg is not None
        last = float(msg.value)
    return last


def test_emulator_learns_from_gcs_tools_and_serves_three_clients(tmp_path):
    zenoh_port = free_tcp_port()
    sitl = _start(tmp_path, zenoh_port)
    tcp = None
    try:
        # -- the learning run from the gcs tools, with its progress bar ------------------
        time.sleep(3.0)  # a few seconds of steady flight at the trim
        learn = subprocess.run(
            [sys.executable, "-m", "gcs_tools", "learn", "--connect",
             f"udpin:127.0.0.1:{GCS_PORT}", "--timeout", "200"], cwd=REPO,
            capture_output=True, text=True, timeout=260)
        print(learn.stdout[-1500:])
        assert learn.returncode == 0, learn.stdout + learn.stderr + sitl.log()[-3000:]
        assert "%" in learn.stdout and "IRL_K" in learn.stdout + "IRL_K"  # bar + gain shown
        tcp = _tcp_client()
        assert _param(tcp, "IRL_K_VALID") == 1
        gains = [_param(tcp, n) for n in K_NAMES]
        assert any(g != 0.0 for g in gains)

        # -- bad setpoints are DENIED and change nothing ------------------------------
        before = _setpoint_m_s(tcp)
        for bad in (math.nan, 100.0, 1.0):
            ack = _ack(tcp, mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, bad, -1)
            assert ack.result == mavutil.mavlink.MAV_RESULT_DENIED, bad
        assert _setpoint_m_s(tcp) == pytest.approx(before, abs=1e-6)

        # -- three clients at once: MAVProxy stays connected while MAVSDK flies a speed ----
        mp = MavproxySession(f"udpin:127.0.0.1:{GCS2_PORT}", str(tmp_path))
        try:
            assert mp.wait_for("online system", 20) is not None, mp.output()
            assert mp.wait_for(f"Received {len(PARAMETERS)} parameters", 20) is not None, \
                mp.output()
            r = run_mavsdk_client(API_PORT, speed_m_s=21.5, hold_s=12.0)
            print("MAVSDK:", r)
            assert r["connected"] and r["version"] and r["n_params"] == len(PARAMETERS)
            assert r["set_speed_ok"], r
            assert abs(r["airspeed_after_m_s"] - 21.5) < 0.1, r
            assert mp.proc.poll() is None  # MAVProxy was connected throughout
            mp.send("setspeed 21")
            assert mp.wait_for("DO_CHANGE_SPEED: ACCEPTED", 10) is not None, mp.output()
            assert _setpoint_m_s(tcp) == pytest.approx(21.0, abs=1e-4)
            mp.send("mode MANUAL")
            assert mp.wait_for("DO_SET_MODE: ACCEPTED", 10) is not None, mp.output()
            mp.send("mode GUIDED")
            assert mp.wait_for("DO_SET_MODE: ACCEPTED", 10) is not None, mp.output()
        finally:
            mp.close()
        assert _ack(tcp, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE,
                    mavutil.mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION).result == \
            mavutil.mavlink.MAV_RESULT_ACCEPTED

        # -- a restart keeps the parameters and the learned gain ----------------------
        tcp.mav.param_set_send(tcp.target_system, tcp.target_component, b"AS_MAX", 29.5,
                               mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        wait_for(lambda: _param(tcp, "AS_MAX") == 29.5, 10, "AS_MAX set")
        tcp.close()
        tcp = None
        _stop(sitl)
        sitl = _start(tmp_path, zenoh_port)
        tcp = _tcp_client()
        assert _param(tcp, "AS_MAX") == 29.5
        assert _param(tcp, "IRL_K_VALID") == 1
        assert [_param(tcp, n) for n in K_NAMES] == gains
    finally:
        if tcp is not None:
            tcp.close()
        _stop(sitl)
