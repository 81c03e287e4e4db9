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


# --- a fleet's vehicle: --instance / --target-system (issue 13) ---------------------------
def test_instance_picks_the_sitl_tcp_link_and_the_vehicle_system_id():
    from autopilot.mavlink.links import LinkPlan
    from gcs_tools import cli, setpoint

    for n in (0, 3, 120, 253):
        assert cli.sitl_tcp_url(n) == f"tcp:127.0.0.1:{LinkPlan.for_instance(n).tcp_port}"
        args = cli.parse(setpoint.build_parser(), ["22", "--instance", str(n)])
        assert (args.connect, args.target_system) == (cli.sitl_tcp_url(n), n + 1)
    args = cli.parse(setpoint.build_parser(), ["22", "--instance", "4", "--connect",
                                               "udpin:127.0.0.1:14554", "--target-system", "9"])
    assert (args.connect, args.target_system) == ("udpin:127.0.0.1:14554", 9)
    args = cli.parse(setpoint.build_parser(), ["22"])
    assert (args.connect, args.target_system) == (cli.DEFAULT_CONNECT, None)


@pytest.mark.parametrize("argv", [["22", "--instance", "254"], ["22", "--instance", "-1"],
                                  ["22", "--target-system", "0"], ["22", "--instance", "x"]])
def test_a_bad_instance_or_target_exits_2_before_connecting(argv, capsys):
    from gcs_tools import setpoint

    from .fakes import never_connect

    assert setpoint.main(argv, connect=never_connect) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_the_target_system_reaches_connect_only_when_asked():
    from gcs_tools import cli

    seen = []

    def connect(url, timeout_s, source_system, signing_key=None, **extra):
        seen.append((url, extra))
        raise __import__("gcs_tools.link", fromlist=["LinkError"]).LinkError("no vehicle")

    for argv in (["22", "--instance", "5"], ["22"]):
        from gcs_tools import setpoint
        assert setpoint.main(argv, connect=connect) == 1
    assert seen == [(cli.sitl_tcp_url(5), {"target_system": 6}), (cli.DEFAULT_CONNECT, {})]
