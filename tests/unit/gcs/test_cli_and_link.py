import pytest

from gcs_tools import __main__ as entry
from gcs_tools import link
from gcs_tools.protocol import mavlink

from .fakes import heartbeat, wire


def test_unknown_or_missing_command_exits_2_with_one_line(capsys):
    assert entry.main(["fly"]) == 2
    assert entry.main([]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown command 'fly'" in err


def test_help_exits_0(capsys):
    assert entry.main(["--help"]) == 0
    assert entry.main(["setpoint", "--help"]) == 0
    assert "--unit" in capsys.readouterr().out


def test_dispatch_reaches_the_command_and_its_validation(capsys):
    assert entry.main(["setpoint", "nan"]) == 2
    assert capsys.readouterr().err == "hfa-gcs setpoint: error: speed 'nan' is not finite\n"


def test_source_system_out_of_range_is_a_usage_error(capsys):
    assert entry.main(["setpoint", "20", "--source-system", "0"]) == 2


def test_vehicle_heartbeats_are_told_from_ground_stations():
    assert link.is_vehicle_heartbeat(heartbeat())
    gcs = wire(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS,
                                                 mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
    assert not link.is_vehicle_heartbeat(gcs)


def test_unsupported_url_is_refused_without_opening_anything():
    with pytest.raises(link.LinkError, match="unsupported connection"):
        link.connect("serial:/dev/ttyUSB0", 0.1)
