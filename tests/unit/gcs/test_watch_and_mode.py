import io
import math

import pytest

from gcs_tools import mode, watch
from gcs_tools.protocol import mavlink

from .fakes import FakeLink, ack, connect_to, heartbeat, named, never_connect, statustext, wire


def _hud(airspeed):
    return wire(mavlink.MAVLink_vfr_hud_message(airspeed, airspeed, 0, 30, 12192.0, 0.0))


def _view(*msgs):
    t = watch.Telemetry()
    for m in msgs:
        t = watch.update(t, m)
    return t


def test_panel_shows_mode_speeds_in_both_units_learning_pitch_altitude():
    att = mavlink.MAVLink_attitude_message(0, 0.0, math.radians(2.8), 0, 0, 0, 0)
    t = _view(heartbeat(8), _hud(20.7264), att, named("AS_SP", 24.384), named("AS_ERR", 3.6576),
              named("LRN_PHASE", 2), named("LRN_PROG", 0.5), statustext("Learning: solving"))
    lines = watch.format_panel(t)
    assert lines[0] == "mode        AUTOTUNE armed"
    assert lines[1] == "airspeed      20.73 m/s   68.00 ft/s"
    assert lines[2] == "setpoint      24.38 m/s   80.00 ft/s"
    assert lines[3] == "track err      3.66 m/s   12.00 ft/s"
    assert lines[4] == "learning    exciting  50%"
    assert lines[5] == "pitch          2.80 deg"
    assert lines[6] == "altitude      12192.0 m"
    assert lines[7] == "last text   Learning: solving"
    assert watch.once_complete(t)


def test_unknown_values_show_dashes_and_panel_height_is_fixed():
    t = _view(heartbeat(3, autopilot=mavlink.MAV_AUTOPILOT_PX4))
    lines = watch.format_panel(t)
    assert len(lines) == len(watch.format_panel(watch.Telemetry())) == 8
    assert lines[0] == "mode        custom 3 armed" and lines[1].endswith("-")
    line = watch.format_line(t, 1.0)
    assert "mode=custom 3" in line and "V=-m/s" in line


def test_non_finite_values_are_not_shown():
    t = _view(_hud(float("nan")), named("AS_SP", float("inf")))
    assert t.airspeed_m_s is None and t.setpoint_m_s is None


def test_screen_redraws_in_place_by_moving_the_cursor_up():
    s = io.StringIO()
    screen = watch.Screen(s)
    screen.draw(["a", "b"])
    screen.draw(["c", "d"])
    assert s.getvalue() == "\x1b[2Ka\n\x1b[2Kb\n\x1b[2F\x1b[2Kc\n\x1b[2Kd\n"


def test_watch_prints_a_line_per_update_when_not_a_tty(capsys):
    link = FakeLink()
    for k in range(8):
        link.push(0.25 * k, _hud(20.0 + k))
    assert watch.main(["--seconds", "2"], connect=connect_to(link)) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) >= 3 and all(line.startswith("t=") for line in lines)
    assert "V=20.75" not in lines[-1] and "V=27.00m/s" in lines[-1]


def test_mode_names_are_case_insensitive_arduplane_numbers():
    assert mode.parse_mode("guided") == ("GUIDED", 15)
    assert mode.parse_mode("MANUAL") == ("MANUAL", 0)
    assert mode.parse_mode(" AutoTune ") == ("AUTOTUNE", 8)
    with pytest.raises(ValueError, match="unknown mode"):
        mode.parse_mode("VTOL")
    assert mode.set_mode_params(15) == (1.0, 15.0)


def test_bad_mode_exits_2_before_connecting(capsys):
    assert mode.main(["HOVER"], connect=never_connect) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_mode_change_is_acked_and_confirmed_by_heartbeat(capsys):
    def vehicle(m, lk):
        if m.get_type() == "COMMAND_LONG":
            return [(0.01, ack(m.command, mavlink.MAV_RESULT_ACCEPTED)),
                    (0.5, heartbeat(int(m.param2)))]
        return []

    link = FakeLink(vehicle)
    assert mode.main(["manual"], connect=connect_to(link)) == 0
    assert capsys.readouterr().out.strip() == "mode MANUAL (0): ACCEPTED; heartbeat shows MANUAL"
    (cmd,) = link.sent_of("COMMAND_LONG")
    assert (cmd.command, cmd.param1, cmd.param2) == (mavlink.MAV_CMD_DO_SET_MODE, 1.0, 0.0)


def test_mode_denied_exits_1(capsys):
    link = FakeLink(lambda m, lk: [(0.01, ack(m.command, mavlink.MAV_RESULT_DENIED)),
                                   (0.02, statustext("Mode 13 not available"))])
    assert mode.main(["TAKEOFF"], connect=connect_to(link)) == 1
    assert "DENIED: Mode 13 not available" in capsys.readouterr().err


def test_ctrl_c_ends_an_open_ended_watch_with_exit_0():
    class Interrupting(FakeLink):
        def recv(self, timeout_s):
            if self.now > 1.0:
                raise KeyboardInterrupt
            return super().recv(timeout_s)

    link = Interrupting()
    assert watch.main([], connect=connect_to(link)) == 0
    assert link.closed
