from gcs_tools import acks
from gcs_tools.protocol import mavlink, result_name

from .fakes import ack, statustext


def test_ack_matching_needs_command_and_our_address_or_broadcast():
    cmd = mavlink.MAV_CMD_DO_SET_MODE
    assert acks.is_ack_for(ack(cmd, 0), cmd, 255, 190)
    assert acks.is_ack_for(ack(cmd, 0, target=(0, 0)), cmd, 255, 190)
    assert not acks.is_ack_for(ack(cmd, 0, target=(255, 191)), cmd, 255, 190)
    assert not acks.is_ack_for(ack(mavlink.MAV_CMD_DO_CHANGE_SPEED, 0), cmd, 255, 190)
    assert not acks.is_ack_for(statustext("x"), cmd, 255, 190)


def test_only_warnings_or_worse_count_as_refusal_reasons():
    assert acks.refusal_reason(statustext("bad", mavlink.MAV_SEVERITY_ERROR)) == "bad"
    assert acks.refusal_reason(statustext("fyi", mavlink.MAV_SEVERITY_INFO)) is None


def test_result_and_command_names_are_short_and_total():
    assert result_name(mavlink.MAV_RESULT_TEMPORARILY_REJECTED) == "TEMPORARILY_REJECTED"
    assert result_name(77) == "RESULT_77"
    assert acks.command_name(mavlink.MAV_CMD_USER_1) == "USER_1"
    assert acks.command_name(65000) == "command 65000"


def test_describe_shows_reason_or_the_wait():
    assert acks.AckResult(1, mavlink.MAV_RESULT_FAILED, reason="x").describe() == "FAILED: x"
    assert acks.AckResult(1, None, waited_s=3.0).describe() == "no COMMAND_ACK within 3 s"


def test_command_long_pads_to_seven_parameters():
    m = acks.command_long(1, 1, 178, (0, 20))
    assert (m.param1, m.param2, m.param7, m.confirmation) == (0, 20, 0, 0)
