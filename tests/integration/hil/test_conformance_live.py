"""`python -m hfa_bus check` against live devices over zenoh on loopback.

The simulated plant (real time) conforms; a broken stub announcing 100 Hz but
publishing 50 Hz, or stamping layout 2.0 on @v1 keys, is reported with clear
messages and exit status 1.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.integration.bus.conftest import REPO, free_port

pytestmark = pytest.mark.integration


def check(vehicle: str, endpoint: str, seconds: float = 3.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hfa_bus", "check", "--vehicle", vehicle,
                           "--seconds", str(seconds), "--connect", endpoint],
                          cwd=REPO, capture_output=True, text=True, timeout=60)


def test_simulated_plant_in_real_time_conforms(spawn):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    plant = spawn(["-m", "plant_sim", "run", "--vehicle", "conf1", "--sync", "realtime",
                   "--listen", endpoint])
    assert "plant conf1: realtime" in plant.wait_line(60)
    result = check("conf1", endpoint)
    assert result.returncode == 0, result.stdout + result.stderr
    out = result.stdout
    for line in ("PASS layout: no rejected payloads", "PASS rate:", "PASS jitter:",
                 "PASS steps: 0 missing steps", "PASS values:",
                 "PASS liveliness: token hfa/conf1/@v1/alive/plant alive throughout",
                 "device conforms"):
        assert line in out, out


def test_stub_at_half_the_announced_rate_is_reported(spawn):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    stub = spawn(["tests/integration/hil/broken_device.py", "--vehicle", "slow1", "--listen",
                  endpoint, "--rate-hz", "50"])
    assert stub.wait_line(30) == "ready"
    result = check("slow1", endpoint)
    assert result.returncode == 1, result.stdout + result.stderr
    rate = next(line for line in result.stdout.splitlines() if line.startswith("FAIL rate:"))
    assert "100 Hz expected (PlantStatus)" in rate
    measured = float(rate.split("FAIL rate: ")[1].split(" Hz")[0])
    assert 35.0 < measured < 55.0, rate  # sleep(20 ms) per loop: at most 50 Hz, late wakeups
    assert "device does NOT conform" in result.stdout


def test_stub_with_layout_version_2_is_reported_as_bad_version(spawn):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    stub = spawn(["tests/integration/hil/broken_device.py", "--vehicle", "v2dev", "--listen",
                  endpoint, "--version-major", "2"])
    assert stub.wait_line(30) == "ready"
    result = check("v2dev", endpoint)
    assert result.returncode == 1, result.stdout + result.stderr
    out = result.stdout
    assert "FAIL layout:" in out and "Sensors payloads rejected: bad_version x" in out, out
    assert "(first: 2.0, expected 1.0+)" in out
    assert "this checker speaks layout 1.0 (magic HFA1, key chunk @v1)" in out
    assert "FAIL sensors: 0 valid Sensors on hfa/v2dev/@v1/sensors" in out


def test_nothing_on_the_bus_fails_with_a_hint():
    result = check("ghost1", f"tcp/127.0.0.1:{free_port()}", seconds=1.0)
    assert result.returncode == 1
    assert "FAIL sensors: 0 valid Sensors" in result.stdout
    assert "FAIL liveliness: token hfa/ghost1/@v1/alive/plant never seen" in result.stdout


def test_bad_arguments_exit_2_with_one_line():
    result = subprocess.run([sys.executable, "-m", "hfa_bus", "check", "--vehicle", "Bad Name"],
                            cwd=REPO, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr.strip().startswith("python -m hfa_bus check: error: invalid vehicle")
