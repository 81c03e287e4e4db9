import pytest

from gcs_tools import acks, setpoint
from gcs_tools.protocol import mavlink

from .fakes import FakeLink, ack, connect_to, never_connect, statustext

CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED


def test_ft_s_is_converted_with_the_exact_foot():
    assert setpoint.parse_speed_m_s("100", "ft/s") == pytest.approx(30.48, abs=1e-12)
    assert setpoint.parse_speed_m_s("25.5") == 25.5


@pytest.mark.parametrize("text, words", [("nan", "not finite"), ("inf", "not finite"),
                                         ("-1", "negative"), ("abc", "not a number"),
                                         ("", "not a number")])
def test_bad_speed_text_is_rejected_with_a_reason(text, words):
    with pytest.raises(ValueError, match=words):
        setpoint.parse_speed_m_s(text)


def test_change_speed_uses_airspeed_type_and_leaves_throttle():
    assert setpoint.change_speed_params(22.0) == (0.0, 22.0, -1.0)


@pytest.mark.parametrize("argv", [["nan"], ["-3"], ["fast"], ["20", "--unit", "knots"], [],
                                  ["20", "--ack-timeout", "0"]])
def test_bad_input_exits_2_with_one_line_before_connecting(argv, capsys):
    assert setpoint.main(argv, connect=never_connect) == 2
    err = capsys.readouterr().err
    assert err.startswith("hfa-gcs setpoint: error: ") and err.count("\n") == 1


def test_accepted_ack_prints_setpoint_in_both_units_and_exits_0(capsys):
    link = FakeLink(lambda m, lk: [(0.01, ack(m.command, mavlink.MAV_RESULT_ACCEPTED))])
    assert setpoint.main(["70", "--unit", "ft/s"], connect=connect_to(link)) == 0
    out = capsys.readouterr().out
    assert "21.34 m/s (70.00 ft/s): ACCEPTED" in out
    (cmd,) = link.sent_of("COMMAND_LONG")
    assert (cmd.command, cmd.param1, cmd.param3) == (CHANGE_SPEED, 0.0, -1.0)
    assert cmd.param2 == pytest.approx(21.336, abs=1e-9)
    assert link.closed


def test_denied_exits_1_with_the_vehicles_reason(capsys):
    def vehicle(m, lk):
        return [(0.01, ack(m.command, mavlink.MAV_RESULT_DENIED)),
                (0.02, statustext("Speed 50 outside 15..30 m/s"))]

    assert setpoint.main(["50"], connect=connect_to(FakeLink(vehicle))) == 1
    err = capsys.readouterr().err
    assert "DENIED: Speed 50 outside 15..30 m/s" in err


def test_unanswered_command_is_resent_with_rising_confirmation_then_fails(capsys):
    link = FakeLink()
    assert setpoint.main(["20", "--ack-timeout", "2.5"], connect=connect_to(link)) == 1
    sent = link.sent_of("COMMAND_LONG")
    assert [m.confirmation for m in sent] == [0, 1, 2]
    assert "no COMMAND_ACK within 2.5 s" in capsys.readouterr().err


def test_ack_for_another_gcs_is_not_taken_as_ours():
    link = FakeLink(lambda m, lk: [(0.01, ack(m.command, mavlink.MAV_RESULT_ACCEPTED,
                                              target=(254, 190)))])
    result = acks.run_command(link, CHANGE_SPEED, (0, 20), timeout_s=1.5)
    assert result.result is None
