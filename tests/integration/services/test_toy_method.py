"""A toy learning method added through the interface alone, flown through the services.

Plant and autopilot as two processes over zenoh in lockstep, the plant at 8 deg (off the
factory gain's 5 deg design point, so the gain in use is not the optimum); the toy
(``toy_method.py``) is registered with ``--method-plugin``, chosen over MAVLink with
``IRL_METHOD`` 7, and learns from the gain in use. Its result is applied by the same checks
as the built-in methods, and the cost gap on plant_sim's linearization at 8 deg falls.
"""

from __future__ import annotations

import json

import pytest
from pymavlink import mavutil

from hfa_harness.campaigns import Judge, learn, read_gain
from hfa_harness.system import flying_system

pytestmark = pytest.mark.integration
INSTANCE = 131
ETA_DEG = 8.0
PLUGIN = "tests.integration.services.toy_method:ToyLeastSquares"


def test_a_toy_method_learns_through_the_services(tmp_path):
    judge = Judge()
    gap_before = judge.gap(judge.start_gain(), ETA_DEG)
    assert gap_before > 5e-3  # measured 1.8e-2: the factory gain is off its optimum here
    with flying_system(tmp_path, tmp_path / "state", INSTANCE,
                       plant_args=("--sync", "lockstep", "--eta-deg", str(ETA_DEG)),
                       autopilot_args=("--method-plugin", PLUGIN)) as (svc, obs, gcs):
        assert gcs.set_param("IRL_METHOD", 8) != 8  # not registered: refused, kept
        assert gcs.set_param("IRL_METHOD", 7) == 7
        ack, text, _ = learn(gcs, obs)
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED, (
            text, gcs.texts, svc.autopilot.log()[-2000:])
        log = svc.autopilot.log()
        assert "learning started (toy least squares, stage 1/1" in log
        episode = json.loads((svc.state_dir / "last_episode.json").read_text())
        assert episode["applied"] and episode["method"] == 7
        assert episode["iterations"] == 8 and len(episode["P_history"]) == 8
        gap_after = judge.gap(read_gain(gcs), ETA_DEG)
        print(f"toy method at {ETA_DEG} deg: cost gap {gap_before:.2e} -> {gap_after:.2e}")
        assert gap_after <= 1e-8  # measured 1.2e-9
