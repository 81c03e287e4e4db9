"""Issue 4 acceptance: plant and autopilot as two processes over zenoh, lockstep.

For Algorithm 1 (full-state sensors) and Algorithm 2 (output-only sensors: V, V' and
the actuators), each: a learning run started over MAVLink (Algorithm 1 from a stored
gain 1.2 x the factory gain, cost gap 1.6e-2; Algorithm 2 from its factory gain, 0.26 off
its own optimum) completes; its gain meets the nonlinear bars of the learning issue
(closed-loop cost on the linearization within 1e-3 of the LQR-PI optimum for Algorithm 1,
here 1e-8, 1e-2 for Algorithm 2); after a +5 ft/s step the airspeed settles within 0.1 ft/s
of the new setpoint and stays there; the model-based baseline flies the same step in the
same run and the two tracking errors (integral of |e|) are within 10 % of each other.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pymavlink import mavutil

from autopilot.baseline import cost_gap, factory_gain, load_design_model, m_bar
from autopilot.learning.augmented import augment, lqr_pi, relative_cost_gap
from autopilot.parameters import ParameterStore, gain_name
from autopilot.settings import control_settings
from autopilot.state_store import StateStore
from hfa_bus import AutopilotMode
from hfa_bus.units import FT_TO_M
from hfa_harness.campaigns import learn
from hfa_harness.system import Gcs, Observer, flying_system, wait_for
from plant_sim.linearize import design_model

pytestmark = pytest.mark.integration
INSTANCE = 80
INSTANCE_ALGORITHM2 = 122
STEP_FT_S = 5.0
BAND_FT_S = 0.1
WINDOW_S = 40.0  # sim time observed after each step


def _weights():
    """(Q, R) of the autopilot's default parameters (what it learns and flies)."""
    s = control_settings(ParameterStore().values())
    return np.diag(s.q_diag), np.diag(s.r_diag)


def _step_metrics(obs: Observer, t0: float, target: float):
    """(settling time, integral |e|, worst |e| in the last 10 s) of a step at sim time t0."""
    obs.wait_sim_time(t0 + WINDOW_S, timeout_s=120)
    samples = obs.window(t0, t0 + WINDOW_S)
    t = np.array([s[0] for s in samples])
    e = np.array([s[1] for s in samples]) - target
    outside = np.nonzero(np.abs(e) > BAND_FT_S)[0]
    settle = (t[outside[-1]] - t0) if len(outside) else 0.0
    iae = float(np.trapezoid(np.abs(e), t))
    tail = float(np.max(np.abs(e[t > t0 + WINDOW_S - 10.0])))
    return settle, iae, tail


def _fly_step(gcs: Gcs, obs: Observer, from_ft_s: float, to_ft_s: float):
    ack = gcs.command(mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, to_ft_s * FT_TO_M, -1)
    assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
    t0 = obs.sim_time()
    return _step_metrics(obs, t0, to_ft_s)


def test_learning_run_then_step_tracks_like_the_baseline(tmp_path):
    # The run starts off the optimum: a stored learned gain 1.2 x the factory gain (the
    # optimum of the learning's Q and R at 5 deg), cost gap 1.58e-2, flown from the start;
    # a learner that kept its start gain fails the bar.
    dm = design_model(math.radians(5.0))
    system = augment(*dm.control_model)
    Q, R = _weights()
    K_start = 1.2 * factory_gain(load_design_model())
    gap_start = relative_cost_gap(system, K_start, Q, R)
    assert 1e-2 < gap_start < 2e-2, gap_start
    StateStore(tmp_path / "state").save("learned_gain", {"algorithm": 1,
                                                         "K": K_start.tolist()})
    with flying_system(tmp_path, tmp_path / "state", INSTANCE,
                       plant_args=("--sync", "lockstep"),
                       mode=AutopilotMode.HOLD_LEARNED) as (svc, obs, gcs):
        K_flown = np.array([[gcs.get_param(gain_name(i, j)) for j in range(8)]
                            for i in range(2)])
        np.testing.assert_allclose(K_flown, K_start, rtol=1e-6)  # float32 over MAVLink
        ack, text, _ = learn(gcs, obs)
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED, (
            text, svc.autopilot.log()[-2000:])
        assert gcs.get_param("IRL_K_VALID") == 1
        episode = json.loads((svc.state_dir / "last_episode.json").read_text())
        assert episode["applied"] and len(episode["data"]["delta_zz"]) >= 200
        assert len(episode["K_history"]) == episode["iterations"] + 1  # K_0 .. K_i
        np.testing.assert_allclose(episode["K_history"][0], K_start)  # from the gain in use
        K = np.array([[gcs.get_param(gain_name(i, j)) for j in range(8)] for i in range(2)])

        K_lqr, _ = lqr_pi(system, Q, R)
        gap = relative_cost_gap(system, K, Q, R)
        rel = np.linalg.norm(K - K_lqr) / np.linalg.norm(K_lqr)
        print(f"learned over the bus: ||K - K_lqr|| / ||K_lqr|| = {rel:.2e}, cost gap "
              f"{gap_start:.2e} -> {gap:.2e}")
        assert gap <= 1e-8, gap  # measured 7.5e-10 (the learning issue's bar was 1e-3)

        _learned_step_then_baseline_step(gcs, obs)


def _learned_step_then_baseline_step(gcs: Gcs, obs: Observer) -> None:
    """+5 ft/s with the learned gain, back, then the same step with the baseline: both
    settle within 0.1 ft/s and stay; their integrals of |e| within 10 %."""
    settle_l, iae_l, tail_l = _fly_step(gcs, obs, 68.0, 68.0 + STEP_FT_S)
    print(f"learned gain: settles in {settle_l:.2f} s, IAE {iae_l:.4f} ft, tail {tail_l:.4f}")
    assert settle_l < WINDOW_S - 10.0 and tail_l <= BAND_FT_S

    _fly_step(gcs, obs, 68.0 + STEP_FT_S, 68.0)  # back to trim speed
    assert gcs.set_param("CTRL_BASELINE", 1) == 1
    wait_for(lambda: obs.status.mode == AutopilotMode.BASELINE, 10, "BASELINE mode")
    settle_b, iae_b, tail_b = _fly_step(gcs, obs, 68.0, 68.0 + STEP_FT_S)
    print(f"baseline gain: settles in {settle_b:.2f} s, IAE {iae_b:.4f} ft, tail {tail_b:.4f}")
    assert settle_b < WINDOW_S - 10.0 and tail_b <= BAND_FT_S
    assert abs(iae_l - iae_b) <= 0.10 * iae_b


def test_algorithm2_learns_from_v_and_actuators_then_tracks_like_the_baseline(tmp_path):
    with flying_system(tmp_path, tmp_path / "state", INSTANCE_ALGORITHM2,
                       plant_args=("--sync", "lockstep", "--measurement", "output"),
                       autopilot_args=("--algorithm", "2")) as (svc, obs, gcs):
        ack, text, _ = learn(gcs, obs)
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED, (
            text, svc.autopilot.log()[-2000:])
        assert gcs.get_param("IRL_K_VALID") == 1
        stored = json.loads((svc.state_dir / "learned_gain.json").read_text())
        assert stored["algorithm"] == 2
        K_bar = np.array(stored["K"])
        assert K_bar.shape == (2, 19)

        dm = load_design_model()  # the autopilot's packaged model = plant_sim's (tested)
        values = ParameterStore().values()
        values["IRL_ALGO"] = 2
        s = control_settings(values)
        gap = cost_gap(dm, K_bar, s)  # its filters on the paper's 6-state design model
        d = dm.design
        K_lqr, _ = lqr_pi(augment(d.A, d.B, d.C), np.diag(s.a2_q_diag()), np.diag(s.r_diag))
        M = m_bar(dm)
        rel = np.linalg.norm(K_bar - K_lqr @ M) / np.linalg.norm(K_lqr @ M)
        print(f"Algorithm 2 over the bus: ||K_bar - K_lqr M_bar|| / ||K_lqr M_bar|| = "
              f"{rel:.2e}, cost gap {gap:.2e}")
        assert math.isfinite(gap) and gap <= 1e-2  # the learning issue's Algorithm 2 bar
        K_view = np.array([[gcs.get_param(gain_name(i, j)) for j in range(8)]
                           for i in range(2)])
        K_lqr_view = np.insert(K_lqr, 2, 0.0, axis=1)  # no h' in the 6-state design model
        assert np.linalg.norm(K_view - K_lqr_view) <= 0.05 * np.linalg.norm(K_lqr)

        _learned_step_then_baseline_step(gcs, obs)
