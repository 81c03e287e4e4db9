"""MAVSDK-Python 4.x (in-process libmavsdk) against the demo's API link."""

import pytest

from autopilot.parameters import PARAMETERS

from .conftest import run_demo, run_mavsdk_client

pytestmark = [pytest.mark.integration, pytest.mark.timeout(150)]
INSTANCE = 50


def test_mavsdk_connects_reads_and_sets_speed(tmp_path):
    with run_demo(INSTANCE, tmp_path) as demo:
        r = run_mavsdk_client(demo.udp("api").peer_port, speed_m_s=22.3, hold_s=5.0)
    assert r["connected"] and r["system_id"] == demo.sysid
    assert r["version"] == [0, 1, 0]
    assert r["airspeed_before_m_s"] == pytest.approx(20.7264, abs=0.5)
    assert r["n_params"] == len(PARAMETERS)
    assert r["as_cruise"] == pytest.approx(20.7264, abs=1e-4)
    assert r["set_speed_ok"], r
    assert r["set_speed_s"] < 0.5
    assert r["airspeed_after_m_s"] == pytest.approx(22.3, abs=0.3)  # tau 1 s, 5 s later
    assert r["still_connected"]
