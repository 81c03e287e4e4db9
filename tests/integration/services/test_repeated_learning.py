"""Issue 11 acceptance: learning that can be repeated, anywhere in the envelope.

Plant and autopilot as two processes over zenoh, lockstep, nonlinear plant, every
learning run started over MAVLink (``MAV_CMD_USER_1``) from the gain in use; the gains
are judged against plant_sim's linearization at the dihedral flown, which the autopilot
never sees (it has only the packaged 5 deg model, for its factory gain).

- 50 Algorithm 1 runs in a row at 5 deg: after every run the gain in use within a cost
  gap of 1e-5 of the Riccati gain (median <= 1e-6), at most 2 rejected, and a rejected
  run never changes the gain;
- 20 Algorithm 2 runs in a row (V and the actuators only): within 1e-3 after every run;
- the envelope model-free: the trim dihedral moved 0 -> 20 deg in 1 deg steps in flight
  (SIM_ETA_DEG over MAVLink), learning at each: within 1e-4 everywhere, 12-20 deg
  (open loop unstable) included;
- a plant started at 8 deg with the autopilot's defaults learns (within 1e-3) and then
  follows a +1.5 m/s step;
- default tier, short: three runs in a row at 7 deg from the factory gain, each at the
  plant's Riccati gain.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink import mavutil

from autopilot.baseline import factory_gain, load_design_model
from hfa_bus.units import FT_TO_M
from hfa_harness.campaigns import Judge, continuation, learn, read_gain, repeated_learning, summary
from hfa_harness.system import flying_system

pytestmark = [pytest.mark.integration, pytest.mark.timeout(2400)]  # hang guards
INSTANCE_REPEAT = 184  # no port shared with any other test instance (N+1, N+10, N+11,
INSTANCE_A2 = 196  # N+29/30/40 rules)
INSTANCE_ENVELOPE = 200
INSTANCE_EIGHT = 204
INSTANCE_SHORT = 158
LOCKSTEP = ("--sync", "lockstep")


def _print(run) -> None:
    verdict = "applied" if run.applied else "REJECTED"
    print(f"run {run.index:2d} at {run.eta_deg:4.1f} deg: {verdict}"
          f" gap {run.gap_before:.2e} -> {run.gap_after:.2e} (waited {run.waited_sim_s:.0f} s)"
          f" {run.text if not run.applied else ''}", flush=True)


@pytest.mark.long
def test_fifty_runs_in_a_row_from_the_gain_in_use_stay_at_the_riccati_gain(tmp_path):
    with flying_system(tmp_path, tmp_path / "state", INSTANCE_REPEAT,
                       plant_args=LOCKSTEP) as (_svc, obs, gcs):
        runs = repeated_learning(gcs, obs, 50, factory_gain(load_design_model()),
                                 on_run=_print)
    print(summary(runs))
    gaps = np.array([r.gap_after for r in runs])
    rejected = [r for r in runs if not r.applied]
    assert len(rejected) <= 2, [r.text for r in rejected]
    assert not any(r.gain_changed for r in rejected)
    assert np.max(gaps) <= 1e-5 and np.median(gaps) <= 1e-6


@pytest.mark.long
def test_twenty_algorithm2_runs_in_a_row_stay_within_1e3(tmp_path):
    K_start = Judge(algorithm=2).start_gain()
    state = tmp_path / "state"
    with flying_system(tmp_path, state, INSTANCE_A2,
                       plant_args=(*LOCKSTEP, "--measurement", "output"),
                       autopilot_args=("--algorithm", "2")) as (_svc, obs, gcs):
        runs = repeated_learning(gcs, obs, 20, K_start, state_dir=state, algorithm=2,
                                 on_run=_print)
    print(summary(runs))
    assert not any(r.gain_changed for r in runs if not r.applied)
    assert max(r.gap_after for r in runs) <= 1e-3


@pytest.mark.long
def test_the_envelope_0_to_20_deg_is_learned_in_flight_model_free(tmp_path):
    etas = list(range(0, 21))
    with flying_system(tmp_path, tmp_path / "state", INSTANCE_ENVELOPE,
                       plant_args=(*LOCKSTEP, "--eta-deg", "0")) as (svc, obs, gcs):
        runs = continuation(gcs, obs, etas, factory_gain(load_design_model()), on_run=_print)
        assert obs.plant.commands_applied > 0
        log = svc.plant.log()
    print(summary(runs))
    assert all(r.applied for r in runs), [(r.eta_deg, r.text) for r in runs if not r.applied]
    assert max(r.gap_after for r in runs) <= 1e-4
    assert "departed" not in log and "holding trim" not in log


def test_three_runs_in_a_row_off_design_reach_and_keep_the_riccati_gain(tmp_path):
    # The default tier's short version of the two campaigns above: a plant at 7 deg (the
    # factory gain, designed at 5 deg, is 8.3e-3 off there), three runs in a row over
    # MAVLink, each from the gain in use and judged at 7 deg. A learner that returned its
    # start gain stays at 8.3e-3.
    judge = Judge()
    K_start = factory_gain(load_design_model())
    assert 5e-3 < judge.gap(K_start, 7.0) < 1e-2
    with flying_system(tmp_path, tmp_path / "state", INSTANCE_SHORT,
                       plant_args=(*LOCKSTEP, "--eta-deg", "7")) as (svc, obs, gcs):
        runs = repeated_learning(gcs, obs, 3, K_start, eta_deg=7.0, judge=judge,
                                 on_run=_print)
        log = svc.plant.log()
    print(summary(runs))
    assert all(r.applied and r.gain_changed for r in runs), [r.text for r in runs]
    # measured over 4 test runs (12 learning runs): 2.4e-12 .. 3.1e-10; the start instant
    # follows the wall clock, so the data differ run to run (offline, over seeds, one run
    # in 12 came to 5e-7): 1e-8
    assert max(r.gap_after for r in runs) <= 1e-8, [r.gap_after for r in runs]
    assert "departed" not in log


def test_a_plant_at_8_deg_learns_with_the_defaults_and_follows_a_speed_step(tmp_path):
    judge = Judge()
    with flying_system(tmp_path, tmp_path / "state", INSTANCE_EIGHT,
                       plant_args=(*LOCKSTEP, "--eta-deg", "8")) as (svc, obs, gcs):
        ack, text, _ = learn(gcs, obs)
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED, text
        gap = judge.gap(read_gain(gcs), 8.0)
        print(f"learned at 8 deg: cost gap {gap:.2e}")
        assert gap <= 1e-3
        target_ft_s = 68.0 + 1.5 / FT_TO_M
        ack = gcs.command(mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, target_ft_s * FT_TO_M, -1)
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
        t0 = obs.sim_time()
        obs.wait_sim_time(t0 + 60.0, timeout_s=120)
        samples = obs.window(t0, t0 + 60.0)
        t = np.array([s[0] for s in samples])
        err_m_s = (np.array([s[1] for s in samples]) - target_ft_s) * FT_TO_M
        outside = np.nonzero(np.abs(err_m_s) > 0.1)[0]
        settle = t[outside[-1]] - t0 if len(outside) else 0.0
        print(f"+1.5 m/s at 8 deg: within 0.1 m/s after {settle:.1f} s")
        assert settle <= 30.0 and np.all(np.abs(err_m_s[t > t0 + 40.0]) <= 0.1)
        assert math.isclose(math.degrees(obs.plant.eta0_rad), 8.0)
        assert "departed" not in svc.plant.log()
