"""SIM_ETA_DEG over MAVLink through the real services: every write moves the plant.

The envelope test (long tier) walks 20 trim moves; in CI one of them was lost (the
autopilot took the ground station's write for an echo of its own mirror of the plant's
status, a race between the MAVLink and service threads) and the test waited 300 s for a
plant that had never been asked. This one makes many moves in quick succession, each
confirmed by the plant's own status and read back from the parameter.
"""

from __future__ import annotations

import math
import time

import pytest

from hfa_harness.campaigns import move_trim
from hfa_harness.system import flying_system

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]
INSTANCE = 250  # no port shared with any other test instance (autopilot/mavlink/links.py)


def _reads_back(gcs, eta: float, timeout_s: float = 5.0) -> None:
    """SIM_ETA_DEG reads ``eta`` within ``timeout_s`` (an echo of the previous write may
    still be on its way; that the value never flips back is test_sim_eta_binding's)."""
    seen = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        seen.append(gcs.get_param("SIM_ETA_DEG"))
        if math.isclose(seen[-1], eta, abs_tol=1e-3):
            return
        time.sleep(0.1)
    raise AssertionError(f"SIM_ETA_DEG never read {eta} in {timeout_s} s: {seen[-5:]}")


def test_sixteen_trim_moves_in_a_row_each_reach_the_plant_and_read_back(tmp_path):
    etas = [6.0, 7.0, 6.5, 8.0, 9.0, 8.5, 10.0, 5.0, 5.5, 6.0, 7.5, 7.0, 9.5, 10.0, 8.0, 5.0]
    with flying_system(tmp_path, tmp_path / "state", INSTANCE,
                       plant_args=("--sync", "lockstep")) as (svc, obs, gcs):
        for eta in etas:
            move_trim(gcs, obs, eta, timeout_s=30.0)
            _reads_back(gcs, eta)  # over MAVLink
        # Out of the parameter's range: refused by the store, the plant stays.
        assert math.isclose(gcs.set_param("SIM_ETA_DEG", 45.0), 5.0, abs_tol=1e-3)
        assert math.isclose(math.degrees(obs.plant.eta0_rad), 5.0, abs_tol=1e-6)
        log = svc.autopilot.log()
    assert log.count("deg requested") == len(etas), log[-2000:]
    assert "not confirmed" not in log
