"""Each gcs_tools command's main([...]) against the demo process on loopback."""

import math
import threading
import time

import pytest
from pymavlink import mavutil

from gcs_tools import learn, log, mode, params, plot, setpoint, watch
from gcs_tools.protocol import GAIN_PARAMS

from .conftest import NO_VEHICLE, TCP, UDPIN, UDPOUT, read_param, wait_for

pytestmark = [pytest.mark.integration, pytest.mark.timeout(90)]


def _nv(m, name, cond=lambda v: True, timeout_s=5.0):
    msg = wait_for(m, "NAMED_VALUE_FLOAT", lambda x: x.name == name and cond(x.value), timeout_s)
    return None if msg is None else msg.value


@pytest.mark.parametrize("url, value, unit, expect_m_s", [
    (UDPIN, "22", "m/s", 22.0), (TCP, "70", "ft/s", 21.336), (UDPOUT, "22.5", "m/s", 22.5)])
def test_setpoint_is_accepted_on_every_link_and_the_airspeed_follows(
        demo, observer, capsys, url, value, unit, expect_m_s):
    assert setpoint.main([value, "--unit", unit, "--connect", url]) == 0
    assert ": ACCEPTED" in capsys.readouterr().out
    assert _nv(observer, "AS_SP", lambda v: abs(v - expect_m_s) < 1e-3) is not None
    hud = wait_for(observer, "VFR_HUD", lambda h: abs(h.airspeed - expect_m_s) < 0.2, 10.0)
    assert hud is not None


def test_out_of_bounds_setpoint_is_denied_with_the_reason_and_changes_nothing(
        demo, observer, capsys):
    assert setpoint.main(["21.25", "--connect", UDPIN]) == 0
    assert _nv(observer, "AS_SP", lambda v: v == 21.25) is not None  # older values drained
    assert setpoint.main(["50", "--connect", UDPIN]) == 1
    err = capsys.readouterr().err
    assert "DENIED: Speed 50 outside" in err and err.count("\n") == 1
    after = [_nv(observer, "AS_SP") for _ in range(3)]  # 2 Hz: the next 1.5 s
    assert after == [21.25, 21.25, 21.25]


def test_no_vehicle_is_a_clear_message_and_exit_1_within_the_timeout(capsys):
    t0 = time.monotonic()
    assert setpoint.main(["20", "--connect", NO_VEHICLE, "--heartbeat-timeout", "1"]) == 1
    assert time.monotonic() - t0 < 3.0
    assert "no vehicle heartbeat on udpin:127.0.0.1:14699 within 1 s" in capsys.readouterr().err


def _matrix(out: str) -> list[list[float]]:
    rows = [line for line in out.splitlines() if line.startswith(("delta_ao", "delta_ec"))]
    return [[float(v) for v in r.split()[1:]] for r in rows]


@pytest.mark.parametrize("extra", [[], ["--autotune"]])
def test_learn_follows_progress_and_prints_the_gain_the_parameters_hold(
        demo, observer, capsys, extra):
    t0 = time.monotonic()
    assert learn.main(["--connect", UDPIN, "--timeout", "30", *extra]) == 0
    elapsed = time.monotonic() - t0
    out = capsys.readouterr().out
    assert "Learning: exciting and recording" in out and "] 100%" in out
    assert "IRL_STATUS 4 (applied)" in out and "IRL_ITERS" in out
    k = _matrix(out)
    assert len(k) == 2 and all(len(row) == 8 for row in k)
    wire = [read_param(observer, name) for name in GAIN_PARAMS]
    assert None not in wire
    assert [v for row in k for v in row] == pytest.approx(wire, rel=1e-4)
    assert elapsed < 15.0


def test_learn_timeout_stops_the_run_and_exits_1(demo, observer, capsys):
    assert learn.main(["--connect", UDPIN, "--timeout", "1"]) == 1
    assert "no result within 1 s (learning stopped)" in capsys.readouterr().err
    hb = wait_for(observer, "HEARTBEAT", lambda h: h.custom_mode == 15, 4.0)
    assert hb is not None
    assert read_param(observer, "IRL_STATUS") == 0  # idle again, not left learning


def test_params_list_get_set_and_rejected_set(demo, capsys):
    assert params.main(["list", "--connect", UDPIN]) == 0
    last = capsys.readouterr().out.splitlines()[-1].split()
    assert last[1] == "of" and last[0] == last[2] and int(last[0]) > 40
    assert params.main(["set", "AS_CRUISE", "21.5", "--connect", TCP]) == 0
    assert capsys.readouterr().out.strip() == "AS_CRUISE = 21.5 (echoed)"
    assert params.main(["get", "AS_CRUISE", "--connect", UDPIN]) == 0
    assert capsys.readouterr().out.split()[:2] == ["AS_CRUISE", "21.5"]
    assert params.main(["set", "AS_MAX", "100", "--connect", UDPIN]) == 1
    err = capsys.readouterr().err
    assert "AS_MAX: set to 100 rejected, vehicle keeps" in err and "outside" in err
    assert params.main(["get", "NO_SUCH", "--connect", UDPIN, "--timeout", "1"]) == 1


def test_mode_changes_are_acked_and_shown_by_the_heartbeat(demo, observer, capsys):
    assert mode.main(["manual", "--connect", UDPIN]) == 0
    assert capsys.readouterr().out.strip() == "mode MANUAL (0): ACCEPTED; heartbeat shows MANUAL"
    assert wait_for(observer, "HEARTBEAT", lambda h: h.custom_mode == 0, 3.0) is not None
    assert mode.main(["GUIDED", "--connect", TCP]) == 0
    assert "heartbeat shows GUIDED" in capsys.readouterr().out
    assert mode.main(["TAKEOFF", "--connect", UDPIN]) == 1
    assert "DENIED" in capsys.readouterr().err


def test_watch_once_shows_every_field(demo, capsys):
    assert watch.main(["--once", "--connect", UDPIN]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 8
    assert lines[0].startswith("mode        GUIDED")
    assert all(not line.rstrip().endswith(" -") for line in lines[:7]), lines


def test_watch_prints_a_line_per_update_for_the_given_time(demo, capsys):
    t0 = time.monotonic()
    assert watch.main(["--seconds", "2.2", "--connect", UDPIN]) == 0
    assert 2.0 < time.monotonic() - t0 < 5.0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) >= 3 and all(" V=" in line and "ft/s" in line for line in lines)


def test_log_during_a_learning_run_is_readable_by_pymavlink_and_plots(demo, tmp_path, capsys):
    tl, png = tmp_path / "run.tlog", tmp_path / "run.png"
    rc = {}
    t = threading.Thread(target=lambda: rc.setdefault(
        "log", log.main(["--out", str(tl), "--seconds", "7", "--connect", TCP])))
    t.start()
    time.sleep(1.0)
    assert setpoint.main(["22", "--connect", UDPIN]) == 0
    assert learn.main(["--connect", UDPIN, "--timeout", "20"]) == 0
    t.join(15)
    assert rc.get("log") == 0
    out = capsys.readouterr().out
    written = int(next(line for line in out.splitlines() if line.startswith("wrote")).split()[1])
    m = mavutil.mavlink_connection(str(tl), dialect="ardupilotmega")
    types = []
    while (msg := m.recv_match()) is not None:
        types.append(msg.get_type())
    m.close()
    assert len(types) == written and {"VFR_HUD", "NAMED_VALUE_FLOAT", "HEARTBEAT"} <= set(types)
    assert plot.main(["--tlog", str(tl), "--out", str(png)]) == 0
    report = capsys.readouterr().out
    assert "1 learning runs" in report
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 20_000


def test_python_dash_m_and_bad_input_exit_codes(demo):
    import subprocess
    import sys

    from .conftest import REPO

    bad = subprocess.run([sys.executable, "-m", "gcs_tools", "setpoint", "nan"], cwd=REPO,
                         capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and bad.stdout == ""
    ok = subprocess.run([sys.executable, "-m", "gcs_tools", "setpoint", "21", "--connect",
                         UDPIN], cwd=REPO, capture_output=True, text=True, timeout=30)
    assert ok.returncode == 0 and "ACCEPTED" in ok.stdout
    assert not math.isnan(float(ok.stdout.split()[2]))
