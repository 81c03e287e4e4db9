"""Commands: acks to the requester, bounds, idempotency, the long-running learn."""

import math

import pytest

from autopilot.mavlink.codec import mavlink
from autopilot.mavlink.commands import DEDUP_WINDOW_S
from autopilot.mavlink.vehicle import Mode
from autopilot.parameters import LearningStatus

from .conftest import acks, of_type

CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED


def _result(msgs, cmd):
    (ack,) = acks(msgs, cmd)
    return ack.result


def test_change_speed_is_acked_to_the_requester_and_applied(world):
    msgs = world.api.command(CHANGE_SPEED, 1, 22.0, -1)  # MAVSDK's set_current_speed form
    (ack,) = acks(msgs, CHANGE_SPEED)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert (ack.target_system, ack.target_component) == (245, 191)
    assert world.vehicle.snapshot().airspeed_setpoint_m_s == 22.0


def test_ack_goes_only_to_the_requesting_peer(world):
    other = ("127.0.0.1", 40000)
    out, _ = world.gcs.send(mavlink.MAVLink_command_long_message(
        1, 1, CHANGE_SPEED, 0, 0, 22.0, 0, 0, 0, 0, 0), 1.0)
    assert {o.peer for o in out} == {("127.0.0.1", 14550)}
    assert other not in world.ep.peers("gcs")


@pytest.mark.parametrize("speed", [float("nan"), float("inf"), 14.0, 31.0, -3.0])
def test_bad_speed_is_denied_and_changes_nothing(world, speed):
    before = world.vehicle.snapshot().airspeed_setpoint_m_s
    msgs = world.gcs.command(CHANGE_SPEED, 0, speed, 0)
    assert _result(msgs, CHANGE_SPEED) == mavlink.MAV_RESULT_DENIED
    assert world.vehicle.snapshot().airspeed_setpoint_m_s == before
    assert not any(c[0] == "setpoint" for c in world.vehicle.calls)
    assert of_type(msgs, "STATUSTEXT")  # the reason is shown


def test_speed_minus_one_changes_nothing_and_minus_two_returns_to_cruise(world):
    world.gcs.command(CHANGE_SPEED, 0, 22.0, 0, now_s=1.0)
    assert _result(world.gcs.command(CHANGE_SPEED, 0, -1, 0, now_s=5.0),
                   CHANGE_SPEED) == mavlink.MAV_RESULT_ACCEPTED
    assert world.vehicle.snapshot().airspeed_setpoint_m_s == 22.0
    world.gcs.command(CHANGE_SPEED, 0, -2, 0, now_s=9.0)
    assert world.vehicle.snapshot().airspeed_setpoint_m_s == pytest.approx(20.7264)


def test_speed_bounds_follow_the_parameters(world):
    assert world.params.set("AS_MAX", 35.0).ok
    assert _result(world.gcs.command(CHANGE_SPEED, 0, 33.0, 0),
                   CHANGE_SPEED) == mavlink.MAV_RESULT_ACCEPTED


def test_climb_speed_type_is_denied(world):
    assert _result(world.gcs.command(CHANGE_SPEED, 2, 3.0, 0),
                   CHANGE_SPEED) == mavlink.MAV_RESULT_DENIED


def test_command_int_and_guided_change_speed_work(world):
    _, msgs = world.gcs.send(mavlink.MAVLink_command_int_message(
        1, 1, 0, mavlink.MAV_CMD_GUIDED_CHANGE_SPEED, 0, 0, 0, 22.0, 1.0, 0, 0, 0, 0), 1.0)
    assert _result(msgs, mavlink.MAV_CMD_GUIDED_CHANGE_SPEED) == mavlink.MAV_RESULT_ACCEPTED
    assert world.vehicle.snapshot().airspeed_setpoint_m_s == 22.0


def test_retransmitted_command_is_acked_again_but_not_re_executed(world):
    for k in range(3):
        msgs = world.api.command(CHANGE_SPEED, 1, 21.5, -1, now_s=1.0 + 0.2 * k)
        assert _result(msgs, CHANGE_SPEED) == mavlink.MAV_RESULT_ACCEPTED
    assert [c for c in world.vehicle.calls if c[0] == "setpoint"] == [("setpoint", 21.5)]
    world.ep.tick(1.0 + DEDUP_WINDOW_S + 1.0)
    world.api.command(CHANGE_SPEED, 1, 21.5, -1, now_s=1.0 + DEDUP_WINDOW_S + 1.0)
    assert len([c for c in world.vehicle.calls if c[0] == "setpoint"]) == 2


@pytest.mark.parametrize("target,answered", [((1, 0), True), ((1, 1), True), ((0, 0), True),
                                             ((2, 1), False), ((1, 2), False)])
def test_target_component_0_and_1_are_accepted(world, target, answered):
    msgs = world.gcs.command(CHANGE_SPEED, 0, 22.0, 0, target=target)
    assert bool(acks(msgs)) is answered


def test_unknown_command_is_unsupported(world):
    cmd = mavlink.MAV_CMD_NAV_TAKEOFF
    assert _result(world.gcs.command(cmd), cmd) == mavlink.MAV_RESULT_UNSUPPORTED


@pytest.mark.parametrize("number,mode", [(0, Mode.MANUAL), (15, Mode.GUIDED)])
def test_do_set_mode_uses_arduplane_numbers(world, number, mode):
    world.vehicle.set_mode(Mode.MANUAL if mode is Mode.GUIDED else Mode.GUIDED)
    msgs = world.gcs.command(mavlink.MAV_CMD_DO_SET_MODE, 1, number)
    assert _result(msgs, mavlink.MAV_CMD_DO_SET_MODE) == mavlink.MAV_RESULT_ACCEPTED
    assert world.vehicle.snapshot().mode is mode


def test_unknown_mode_is_denied(world):
    msgs = world.gcs.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 11)  # RTL: not implemented
    assert _result(msgs, mavlink.MAV_CMD_DO_SET_MODE) == mavlink.MAV_RESULT_DENIED
    assert world.vehicle.snapshot().mode is Mode.GUIDED


def test_set_mode_message_changes_mode(world):
    _, msgs = world.gcs.send(mavlink.MAVLink_set_mode_message(
        1, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0), 1.0)
    assert world.vehicle.snapshot().mode is Mode.MANUAL
    assert acks(msgs)[0].result == mavlink.MAV_RESULT_ACCEPTED


def test_autotune_enable_is_acked_at_once_and_starts_learning(world):
    msgs = world.gcs.command(mavlink.MAV_CMD_DO_AUTOTUNE_ENABLE, 1)
    assert _result(msgs, mavlink.MAV_CMD_DO_AUTOTUNE_ENABLE) == mavlink.MAV_RESULT_ACCEPTED
    assert world.vehicle.snapshot().learning_phase.active
    world.gcs.command(mavlink.MAV_CMD_DO_AUTOTUNE_ENABLE, 0, now_s=3.0)
    assert world.vehicle.snapshot().learning_phase is LearningStatus.IDLE


def test_long_running_learn_reports_progress_and_one_final_ack(world):
    learn = mavlink.MAV_CMD_USER_1
    first = acks(world.api.command(learn, now_s=0.0), learn)
    assert [a.result for a in first] == [mavlink.MAV_RESULT_IN_PROGRESS]
    times, results, progress = [], [], []
    for k in range(1, 600):  # 6 s at 10 ms
        t = k * 0.01
        world.vehicle.step(0.01)
        out = world.ep.tick(t)
        if k == 100:  # a duplicate from the same requester while running
            dup = acks(world.api.command(learn, now_s=t), learn)
            assert [a.result for a in dup] == [mavlink.MAV_RESULT_IN_PROGRESS]
        for a in acks(world.api.decode(out), learn):
            times.append(t)
            results.append(a.result)
            progress.append(a.progress)
    finals = [r for r in results if r != mavlink.MAV_RESULT_IN_PROGRESS]
    assert finals == [mavlink.MAV_RESULT_ACCEPTED] and results[-1] == finals[0]
    gaps = [b - a for a, b in zip([0.0, *times[:-1]], times, strict=True)]
    assert max(gaps) <= 1.0
    assert progress[:-1] == sorted(progress[:-1]) and 0 < progress[-2] < 100
    assert progress[-1] == 100


def test_learn_from_another_client_while_running_is_temporarily_rejected(world):
    learn = mavlink.MAV_CMD_USER_1
    world.api.command(learn, now_s=0.0)
    msgs = world.gcs.command(learn, now_s=0.1)
    assert _result(msgs, learn) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED


def test_stopped_learn_ends_with_one_failed_ack(world):
    learn = mavlink.MAV_CMD_USER_1
    world.api.command(learn, now_s=0.0)
    world.gcs.command(mavlink.MAV_CMD_DO_AUTOTUNE_ENABLE, 0, now_s=0.5)
    finals = [a.result for a in acks(world.api.decode(world.run(0.5, 2.0)), learn)
              if a.result != mavlink.MAV_RESULT_IN_PROGRESS]
    assert finals == [mavlink.MAV_RESULT_FAILED]


def test_learn_refused_by_the_vehicle_gets_one_final_ack(world):
    world.vehicle.set_plant_connected(False)
    learn = mavlink.MAV_CMD_USER_1
    msgs = world.api.command(learn)
    assert _result(msgs, learn) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED


def test_request_message_autopilot_version_acks_then_sends(world):
    msgs = world.gcs.command(mavlink.MAV_CMD_REQUEST_MESSAGE,
                             mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    types = [m.get_type() for m in msgs if m.get_type() in ("COMMAND_ACK",
                                                            "AUTOPILOT_VERSION")]
    assert types == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    av = of_type(msgs, "AUTOPILOT_VERSION")[0]
    assert av.uid != 0
    caps = av.capabilities
    assert caps & mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert caps & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
    assert not caps & mavlink.MAV_PROTOCOL_CAPABILITY_FTP
    assert not caps & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE


def test_legacy_capabilities_request_gets_autopilot_version(world):
    msgs = world.gcs.command(mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert of_type(msgs, "AUTOPILOT_VERSION")


@pytest.mark.parametrize("msg_id", [395, 397, 435, 99999])
def test_request_for_unproducible_message_is_unsupported(world, msg_id):
    # 395 COMPONENT_INFORMATION, 397 COMPONENT_METADATA, 435 AVAILABLE_MODES (QGC asks at connect)
    msgs = world.gcs.command(mavlink.MAV_CMD_REQUEST_MESSAGE, msg_id)
    assert _result(msgs, mavlink.MAV_CMD_REQUEST_MESSAGE) == mavlink.MAV_RESULT_UNSUPPORTED


def test_home_position_on_request(world):
    msgs = world.gcs.command(mavlink.MAV_CMD_GET_HOME_POSITION)
    assert _result(msgs, mavlink.MAV_CMD_GET_HOME_POSITION) == mavlink.MAV_RESULT_ACCEPTED
    (home,) = of_type(msgs, "HOME_POSITION")
    assert home.latitude == int(round(-35.363262e7))


def test_get_message_interval_reports_the_link_setting(world):
    msgs = world.gcs.command(mavlink.MAV_CMD_GET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_VFR_HUD)
    (mi,) = of_type(msgs, "MESSAGE_INTERVAL")
    assert mi.interval_us == 250_000


def test_heartbeat_interval_cannot_be_changed(world):
    msgs = world.gcs.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 100_000)
    assert _result(msgs, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL) == mavlink.MAV_RESULT_DENIED


def test_timesync_and_ping_are_answered(world):
    _, msgs = world.gcs.send(mavlink.MAVLink_timesync_message(0, 123456789), 2.0)
    (ts,) = of_type(msgs, "TIMESYNC")
    assert ts.ts1 == 123456789 and ts.tc1 == int(2.0 * 1e9)
    _, msgs = world.gcs.send(mavlink.MAVLink_ping_message(42, 7, 0, 0), 2.0)
    (ping,) = of_type(msgs, "PING")
    assert (ping.time_usec, ping.seq, ping.target_system) == (42, 7, 255)


def test_mission_list_is_empty(world):
    _, msgs = world.gcs.send(mavlink.MAVLink_mission_request_list_message(1, 1, 0), 1.0)
    (mc,) = of_type(msgs, "MISSION_COUNT")
    assert mc.count == 0 and mc.target_system == 255


def test_ftp_is_nakked_at_once(world):
    payload = [0] * 251
    payload[0:2] = [5, 0]  # seq 5
    payload[3] = 4  # OpenFileRO
    _, msgs = world.gcs.send(mavlink.MAVLink_file_transfer_protocol_message(
        0, 1, 1, payload), 1.0)
    (ftp,) = of_type(msgs, "FILE_TRANSFER_PROTOCOL")
    p = ftp.payload
    assert p[0] == 6 and p[3] == 129 and p[5] == 4 and p[4] == 1 and p[12] != 0


def test_handler_failure_answers_failed_and_keeps_running(world):
    def boom(_m_s):
        raise RuntimeError("core bug")

    world.vehicle.set_airspeed_setpoint = boom
    msgs = world.gcs.command(CHANGE_SPEED, 0, 22.0, 0)
    assert _result(msgs, CHANGE_SPEED) == mavlink.MAV_RESULT_FAILED
    assert world.ep.counters["handler_errors"] == 1
    assert of_type(world.gcs.decode(world.run(1.0, 2.1)), "HEARTBEAT")
    assert not math.isnan(world.vehicle.snapshot().airspeed_setpoint_m_s)
