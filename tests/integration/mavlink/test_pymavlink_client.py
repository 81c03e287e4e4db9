"""A plain pymavlink script against the demo on loopback (UDP GCS link and TCP)."""

import time

import pytest
from pymavlink import mavutil

from autopilot.parameters import PARAMETERS

from .conftest import connect_pymavlink, run_demo, wait_heartbeat_from, wait_msg

pytestmark = [pytest.mark.integration, pytest.mark.timeout(120)]
INSTANCE = 34


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    with run_demo(INSTANCE, tmp_path_factory.mktemp("demo34")) as d:
        yield d


@pytest.fixture
def gcs(demo):
    m = connect_pymavlink(f"udpin:127.0.0.1:{demo.udp('gcs').peer_port}")
    assert wait_heartbeat_from(m, demo.sysid) is not None
    yield m
    m.close()


def _ack(m, command, timeout_s=2.0):
    return wait_msg(m, "COMMAND_ACK", timeout_s, lambda a: a.command == command)


def test_heartbeat_identity_and_mode_name(gcs, demo):
    hb = wait_msg(gcs, "HEARTBEAT")
    assert hb.get_srcSystem() == demo.sysid and hb.get_srcComponent() == 1
    assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert gcs.flightmode in ("GUIDED", "MANUAL", "AUTOTUNE")


def test_full_parameter_download(gcs):
    t0 = time.monotonic()
    gcs.mav.param_request_list_send(gcs.target_system, 0)
    seen = {}
    while len(seen) < len(PARAMETERS) and time.monotonic() - t0 < 5:
        pv = wait_msg(gcs, "PARAM_VALUE", 1.0)
        if pv is not None:
            seen[pv.param_id] = pv.param_value
    assert set(seen) == {d.name for d in PARAMETERS}
    assert time.monotonic() - t0 < 2.0


def test_setspeed_is_acked_and_airspeed_follows(gcs):
    gcs.mav.command_long_send(gcs.target_system, 0, mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED, 0,
                              0, 22.4, 0, 0, 0, 0, 0)
    ack = _ack(gcs, mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED)
    assert ack is not None and ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
    assert ack.target_system == 255 and ack.target_component == 190
    hud = wait_msg(gcs, "VFR_HUD", 8.0, lambda h: h.airspeed > 22.2)
    assert hud is not None


def test_nan_setpoint_is_denied(gcs):
    gcs.mav.command_long_send(gcs.target_system, 1, mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED, 0,
                              0, float("nan"), 0, 0, 0, 0, 0)
    ack = _ack(gcs, mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED)
    assert ack.result == mavutil.mavlink.MAV_RESULT_DENIED


def test_mode_change_with_mavutil(gcs):
    gcs.set_mode_apm(gcs.mode_mapping()["MANUAL"])
    hb = wait_msg(gcs, "HEARTBEAT", 3.0, lambda h: h.custom_mode == 0)
    assert hb is not None
    gcs.set_mode_apm(gcs.mode_mapping()["GUIDED"])
    assert wait_msg(gcs, "HEARTBEAT", 3.0, lambda h: h.custom_mode == 15) is not None


def test_long_running_learn_over_udp(gcs):
    gcs.mav.command_long_send(gcs.target_system, 1, mavutil.mavlink.MAV_CMD_USER_1, 0,
                              0, 0, 0, 0, 0, 0, 0)
    results = []
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        a = _ack(gcs, mavutil.mavlink.MAV_CMD_USER_1, 1.5)
        assert a is not None, "an ack at least every second"
        results.append(a.result)
        if a.result != mavutil.mavlink.MAV_RESULT_IN_PROGRESS:
            break
    assert results[0] == mavutil.mavlink.MAV_RESULT_IN_PROGRESS
    assert results[-1] == mavutil.mavlink.MAV_RESULT_ACCEPTED
    gcs.param_fetch_one("IRL_K_VALID")
    pv = wait_msg(gcs, "PARAM_VALUE", 2.0, lambda p: p.param_id == "IRL_K_VALID")
    assert pv.param_value == 1.0


def test_tcp_client_gets_heartbeats_and_answers(demo):
    m = connect_pymavlink(f"tcp:127.0.0.1:{demo.tcp_port}")
    try:
        assert wait_heartbeat_from(m, demo.sysid) is not None
        m.mav.command_long_send(demo.sysid, 1, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                mavutil.mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                                0, 0, 0, 0, 0, 0)
        av = wait_msg(m, "AUTOPILOT_VERSION", 3.0)
        assert av is not None and av.uid != 0
    finally:
        m.close()


def test_parameters_survive_a_restart(tmp_path):
    instance = 36
    with run_demo(instance, tmp_path) as d:
        m = connect_pymavlink(f"udpin:127.0.0.1:{d.udp('gcs').peer_port}")
        assert wait_heartbeat_from(m, d.sysid)
        m.param_set_send("AS_MAX", 27.5)
        pv = wait_msg(m, "PARAM_VALUE", 3.0, lambda p: p.param_id == "AS_MAX")
        assert pv.param_value == 27.5
        m.close()
    with run_demo(instance, tmp_path) as d:
        m = connect_pymavlink(f"udpin:127.0.0.1:{d.udp('gcs').peer_port}")
        assert wait_heartbeat_from(m, d.sysid)
        m.param_fetch_one("AS_MAX")
        pv = wait_msg(m, "PARAM_VALUE", 3.0, lambda p: p.param_id == "AS_MAX")
        assert pv.param_value == 27.5
        m.close()
    # the tlog is readable by pymavlink and holds both directions
    log = mavutil.mavlink_connection(str(d.tlog))
    types = set()
    for _ in range(5000):
        msg = log.recv_match()
        if msg is None:
            break
        types.add(msg.get_type())
    assert {"HEARTBEAT", "PARAM_REQUEST_READ", "PARAM_VALUE", "PARAM_SET"} <= types
