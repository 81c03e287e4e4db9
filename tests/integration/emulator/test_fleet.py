"""Issue 13: a fleet from one command, and vehicles spread over two hosts' routers.

``python -m autopilot fleet --vehicles 3``: every vehicle answers on its own MAVLink ports
with its own system id and flies; SIGINT stops the lot, leaving no process behind. Two
routers meshed on loopback stand for two hosts: the plants on one (``--role plants``), the
autopilots on the other (``--role autopilots --router-connect``), and a learning run goes
across them.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from autopilot.fleet import vehicles
from hfa_harness.system import Process, free_tcp_port, wait_for

pytestmark = [pytest.mark.integration, pytest.mark.timeout(400)]
FIRST_INSTANCE = 244  # 244, 246, 248: no port shared with any other test instance (N+1,
# N+10, N+11, N+29/30/40 rules; the fleet spaces its own instances the same way)


def _children(pid: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == pid:
                        out.append(int(entry))
            except (OSError, ValueError, IndexError):
                pass
    return out


def _heartbeat(v, timeout_s: float = 30.0):
    m = mavutil.mavlink_connection(f"tcp:127.0.0.1:{v.tcp_port}", source_system=248)
    try:
        return m.wait_heartbeat(timeout=timeout_s), m
    except Exception:
        m.close()
        raise


def _stop(proc: Process) -> float:
    children = _children(proc.pid)
    t0 = time.monotonic()
    proc.proc.send_signal(signal.SIGINT)
    proc.proc.wait(timeout=10)
    took = time.monotonic() - t0
    time.sleep(0.5)
    alive = [c for c in children if os.path.exists(f"/proc/{c}")]
    assert not alive, f"children left: {alive}"
    return took


def test_a_fleet_of_three_flies_with_its_own_ids_and_ports_and_stops_cleanly(tmp_path):
    port = free_tcp_port()
    fleet = Process("fleet", ["-m", "autopilot", "fleet", "--vehicles", "3", "--router-port",
                              str(port), "--first-instance", str(FIRST_INSTANCE),
                              "--state-dir", str(tmp_path / "state")], tmp_path)
    try:
        wait_for(lambda: "Ctrl-C to stop." in fleet.log(), 60, "the fleet")
        fleet_vehicles = vehicles(3, FIRST_INSTANCE)
        for v in fleet_vehicles:
            assert f"tcp:127.0.0.1:{v.tcp_port}" in fleet.log()
            assert f"--instance {v.instance}" in fleet.log()
            hb, m = _heartbeat(v)
            try:
                assert hb is not None and m.target_system == v.system_id, v
                hud = m.recv_match(type="VFR_HUD", blocking=True, timeout=10)
                assert hud is not None and abs(hud.airspeed - 20.73) < 0.2  # flying at trim
            finally:
                m.close()
        # A ground tool addresses one vehicle of the fleet by its instance.
        target = fleet_vehicles[1]
        gcs = subprocess.run([sys.executable, "-m", "gcs_tools", "setpoint", "21.5",
                              "--instance", str(target.instance)], capture_output=True,
                             text=True, timeout=60)
        assert gcs.returncode == 0, gcs.stdout + gcs.stderr
        for v in fleet_vehicles:  # only that one's reference moved
            hb, m = _heartbeat(v)
            try:
                want = 21.5 if v is target else 20.73
                deadline, hud = time.monotonic() + 30, None
                while time.monotonic() < deadline:
                    hud = m.recv_match(type="VFR_HUD", blocking=True, timeout=5)
                    if hud is not None and abs(hud.airspeed - want) < 0.1:
                        break
                assert hud is not None and abs(hud.airspeed - want) < 0.1, (v, hud)
            finally:
                m.close()
        took = _stop(fleet)
        print(f"fleet of 3 stopped in {took:.2f} s")
        assert took < 5.0
    finally:
        fleet.stop()


def test_plants_and_autopilots_on_two_meshed_routers_learn_across_them(tmp_path):
    pa, pb = free_tcp_port(), free_tcp_port()
    plants = Process("plants", ["-m", "autopilot", "fleet", "--vehicles", "1", "--role",
                                "plants", "--router-port", str(pa), "--state-dir",
                                str(tmp_path / "a")], tmp_path)
    pilots = None
    try:
        wait_for(lambda: "Ctrl-C to stop." in plants.log(), 60, "the plants' host")
        pilots = Process("pilots", ["-m", "autopilot", "fleet", "--vehicles", "1", "--role",
                                    "autopilots", "--router-port", str(pb),
                                    "--router-connect", f"tcp/127.0.0.1:{pa}",
                                    "--first-instance", str(FIRST_INSTANCE),
                                    "--state-dir", str(tmp_path / "b")], tmp_path)
        wait_for(lambda: "Ctrl-C to stop." in pilots.log(), 60, "the autopilots' host")
        v = vehicles(1, FIRST_INSTANCE)[0]
        hb, m = _heartbeat(v)
        try:
            deadline = time.monotonic() + 240
            result = None
            while time.monotonic() < deadline and result is None:
                m.mav.command_long_send(m.target_system, m.target_component,
                                        mavutil.mavlink.MAV_CMD_USER_1, 0, 1, 0, 0, 0, 0, 0, 0)
                first = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
                if first is None or first.result == mavutil.mavlink.MAV_RESULT_DENIED:
                    time.sleep(2.0)  # no plant yet across the mesh, or not steady yet
                    continue
                while time.monotonic() < deadline:
                    ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=1)
                    if ack is not None and ack.result != mavutil.mavlink.MAV_RESULT_IN_PROGRESS:
                        result = ack.result
                        break
            assert result == mavutil.mavlink.MAV_RESULT_ACCEPTED, pilots.log()[-3000:]
        finally:
            m.close()
        _stop(pilots)
        _stop(plants)
    finally:
        for p in (pilots, plants):
            if p is not None:
                p.stop()
