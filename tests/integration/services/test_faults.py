"""Issue 4 fault acceptance: crashes, restarts, malformed payloads, refused requests.

Each test runs real processes on loopback, bounded in wall time, stopped by PID.
"""

from __future__ import annotations

import time

import pytest
from pymavlink import mavutil

from hfa_bus import AutopilotMode, Keys, WatchdogState, ZenohBus, ZenohConfig
from hfa_bus.units import FT_TO_M
from hfa_harness.campaigns import learn
from hfa_harness.system import Gcs, Observer, Services, wait_for

pytestmark = pytest.mark.integration


def _wait_text(gcs: Gcs, needle: str, timeout_s: float) -> float:
    """Wall time at which a STATUSTEXT containing ``needle`` arrived."""
    if any(needle in t for t in gcs.texts):  # already read while waiting for an ack
        gcs.texts.clear()
        return time.monotonic()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = gcs.m.recv_match(type="STATUSTEXT", blocking=True, timeout=0.1)
        if msg is not None:
            gcs.keep_text(msg)  # a long text comes in chunks: joined
            if any(needle in t for t in gcs.texts):
                gcs.texts.clear()
                return time.monotonic()
    raise AssertionError(f"no STATUSTEXT with {needle!r} in {timeout_s} s")


def test_plant_killed_gives_failsafe_within_half_a_second_and_hold_when_back(tmp_path):
    svc = Services(tmp_path, tmp_path / "state", 84, plant_args=("--sync", "realtime"))
    gcs = obs = None
    try:
        svc.start_plant()
        svc.start_autopilot()
        obs = Observer(svc.endpoints)
        gcs = Gcs(84)
        wait_for(lambda: obs.status is not None and obs.status.mode == AutopilotMode.HOLD,
                 30, "HOLD")
        t_kill = time.monotonic()
        svc.plant.kill9()
        t_fs = _wait_text(gcs, "Failsafe", 5.0)
        print(f"failsafe {1e3 * (t_fs - t_kill):.0f} ms after kill -9 of the plant")
        assert t_fs - t_kill <= 0.5
        wait_for(lambda: obs.status.mode == AutopilotMode.FAILSAFE, 5, "FAILSAFE status")
        svc.start_plant()  # a plant comes back on the same endpoint
        wait_for(lambda: obs.status.mode == AutopilotMode.HOLD, 30, "HOLD again")
    finally:
        for c in (gcs, obs):
            if c is not None:
                c.close()
        svc.stop()


def test_autopilot_killed_makes_the_real_time_plant_hold_trim_within_the_watchdog(tmp_path):
    svc = Services(tmp_path, tmp_path / "state", 86, plant_args=("--sync", "realtime"))
    obs = None
    try:
        svc.start_plant()
        svc.start_autopilot()
        obs = Observer(svc.endpoints)
        wait_for(lambda: obs.plant is not None and obs.plant.watchdog == WatchdogState.COMMANDED,
                 30, "plant commanded")
        t_kill = time.monotonic()
        svc.autopilot.kill9()
        wait_for(lambda: obs.plant.watchdog == WatchdogState.HOLDING_TRIM, 5, "trim hold")
        dt = time.monotonic() - t_kill
        print(f"plant holding trim {1e3 * dt:.0f} ms after kill -9 of the autopilot "
              f"(watchdog 200 ms)")
        # 0.2 s watchdog, plus one sensor period and the status message on loopback
        assert dt <= 0.2 + 0.1
    finally:
        if obs is not None:
            obs.close()
        svc.stop()


def test_restarted_autopilot_flies_the_same_learned_gain(tmp_path):
    svc = Services(tmp_path, tmp_path / "state", 88, plant_args=("--sync", "lockstep"))
    gcs = obs = None
    try:
        svc.start_plant()
        svc.start_autopilot()
        obs = Observer(svc.endpoints)
        gcs = Gcs(88)
        wait_for(lambda: obs.status is not None and obs.status.mode == AutopilotMode.HOLD,
                 30, "HOLD")
        ack, text, _ = learn(gcs, obs)  # waits for steady flight
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED, text
        names = [f"IRL_K{i}_{j}" for i in range(2) for j in range(8)]
        before = [gcs.get_param(n) for n in names]
        gcs.close()
        svc.autopilot.kill9()
        svc.start_autopilot()
        gcs = Gcs(88)
        wait_for(lambda: obs.status.mode == AutopilotMode.HOLD_LEARNED, 30, "HOLD_LEARNED")
        after = [gcs.get_param(n) for n in names]
        assert after == before and any(v != 0.0 for v in after)
    finally:
        for c in (gcs, obs):
            if c is not None:
                c.close()
        svc.stop()


def test_malformed_payloads_are_dropped_and_counted_and_nothing_crashes(tmp_path):
    svc = Services(tmp_path, tmp_path / "state", 100, plant_args=("--sync", "realtime"))
    obs = bus = None
    try:
        svc.start_plant()
        svc.start_autopilot()
        obs = Observer(svc.endpoints)
        wait_for(lambda: obs.status is not None and obs.status.mode == AutopilotMode.HOLD,
                 30, "HOLD")
        keys = Keys("vfa1")
        bus = ZenohBus.open(ZenohConfig(connect=svc.endpoints))
        time.sleep(0.5)
        junk = [b"", b"HFA1", b"\x00" * 64, b"HFA1\xff\xff" + b"\x00" * 58, b"x" * 1000]
        for _ in range(20):
            for payload in junk:
                bus.publish(keys.actuator_cmd, payload)
                bus.publish(keys.sensors, payload)
                bus.publish(keys.sensor_burst, payload)
        t0 = obs.sim_time()
        wait_for(lambda: obs.plant.commands_dropped >= 100, 10, "drops counted by the plant")
        obs.wait_sim_time(t0 + 2.0, 10)  # still flying
        assert svc.plant.proc.poll() is None and svc.autopilot.proc.poll() is None
        assert obs.status.mode == AutopilotMode.HOLD
        assert "dropped payload" in svc.autopilot.log()
    finally:
        for c in (bus, obs):
            if c is not None:
                c.close()
        svc.stop()


def test_learning_is_refused_with_a_reason_without_plant_and_while_not_steady(tmp_path):
    svc = Services(tmp_path, tmp_path / "state", 102, plant_args=("--sync", "realtime"))
    gcs = obs = None
    try:
        svc.start_autopilot()  # no plant yet
        gcs = Gcs(102)
        ack = gcs.command(mavutil.mavlink.MAV_CMD_USER_1, timeout_s=5)
        assert ack.result != mavutil.mavlink.MAV_RESULT_ACCEPTED
        _wait_text(gcs, "no plant", 3.0)
        svc.start_plant()
        obs = Observer(svc.endpoints)
        wait_for(lambda: obs.status is not None and obs.status.mode == AutopilotMode.HOLD,
                 30, "HOLD")
        gcs.set_param("CTRL_BASELINE", 1)  # a gain that moves the airspeed quickly
        ack = gcs.command(mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 73.0 * FT_TO_M, -1)
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
        time.sleep(0.3)
        ack = gcs.command(mavutil.mavlink.MAV_CMD_USER_1, timeout_s=5)
        assert ack.result != mavutil.mavlink.MAV_RESULT_ACCEPTED
        _wait_text(gcs, "not steady", 3.0)
    finally:
        for c in (gcs, obs):
            if c is not None:
                c.close()
        svc.stop()
