"""Learning that has something to learn (issue 23), default tier, no bus: the autopilot's
core and the plant's core in one loop (``hfa_harness.offline``), nonlinear plant, noise-free
sensors, Algorithm 1 with the default parameters.

Each run starts off the optimum of the learning's own Q and R (a gain in use 20 % larger
than the factory gain, or a plant at another dihedral than the factory gain's 5 deg design
point), so a learner that returned its start gain fails here: the gap must fall from about
1e-2 to a bar a small factor above what was measured. The long tier's campaigns
(tests/integration/services/test_repeated_learning.py: 50 runs in a row, the 0-20 deg
envelope) are the same properties at length, through the services.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.baseline import factory_gain, load_design_model, with_model
from autopilot.core import AutopilotCore
from autopilot.gains import GAIN_LEARNED
from autopilot.parameters import ParameterStore
from autopilot.settings import control_settings
from hfa_bus import AutopilotMode
from hfa_harness import offline
from hfa_harness.campaigns import Judge
from plant_sim.core import PlantConfig, PlantCore

SCALE = 1.2  # the gain in use: the factory gain x 1.2, cost gap 1.58e-2 at 5 deg


def _vehicle(eta_deg: float, learned_K=None, seed: int = 0):
    s = with_model(control_settings(ParameterStore().values(), seed=seed), load_design_model())
    core = AutopilotCore(s, learned_K=learned_K)
    plant = PlantCore(PlantConfig(eta0_rad=math.radians(eta_deg)))
    offline.fly(core, plant, s.steady_time_s + 1.0)
    return s, core, plant


def _learn(s, core, plant):
    """One run from the gain in use, its job solved as the service solves it: the results."""
    for _ in range(200):  # until steady (a run right after an applied one waits for it)
        if core.steady()[0]:
            break
        offline.fly(core, plant, 1.0)
    out = core.start_learning()
    assert out.accepted, out.reason
    results = []
    for _ in range(100_000):
        offline.advance(core, plant)
        job = core.pending_solve()
        if job is not None:
            results.append(job.run())
            core.finish_learning(results[-1])
        if core.modes.mode is not AutopilotMode.LEARNING:
            break
    assert results, "the run ended without a solve"
    assert plant.resets_on_divergence == 0
    return results


def test_three_runs_in_a_row_from_the_gain_in_use_reach_and_keep_the_riccati_gain():
    # Measured (seed 0): gap 1.58e-2 -> 5.0e-10 -> 6.3e-10 -> 1.1e-10, each run applied;
    # other seeds: 6e-12 .. 5e-7. A learner that returns its start gain stays at 1.58e-2.
    judge = Judge()
    K = SCALE * factory_gain(load_design_model())
    gap_start = judge.gap(K, 5.0)
    assert 1e-2 < gap_start < 2e-2, gap_start  # far from the optimum of the run's Q and R
    s, core, plant = _vehicle(5.0, learned_K=K)
    assert core.gain_source == GAIN_LEARNED
    np.testing.assert_array_equal(core.gain.K, K)
    gaps = [gap_start]
    for run in range(3):
        K_before = core.gain.K.copy()
        results = _learn(s, core, plant)
        assert [r.accepted for r in results] == [True], [r.reason for r in results]
        assert core.modes.mode is AutopilotMode.HOLD_LEARNED
        assert not np.array_equal(core.gain.K, K_before), f"run {run}: the gain did not move"
        gaps.append(judge.gap(core.gain.K, 5.0))
    print("three runs at 5 deg from 1.2 x the factory gain: gaps",
          " ".join(f"{g:.2e}" for g in gaps))
    assert max(gaps[1:]) <= 1e-8, gaps  # measured at most 6.3e-10


@pytest.mark.parametrize(("eta_deg", "gap_before", "bar"), [
    (8.0, 1.78e-2, 2e-8),  # measured 1.6e-9 (seed 0; seeds 1-3: 1e-11 .. 1e-8)
    (10.0, 4.61e-2, 1e-9),  # measured 7.3e-11 (seed 0; seeds 1-3: 9e-10 .. 7e-9)
])
def test_off_design_the_factory_gain_is_learned_to_the_plants_riccati_gain(eta_deg, gap_before,
                                                                           bar):
    # The plant at another dihedral than the factory gain's design point (5 deg); the
    # autopilot has only its packaged 5 deg model and learns from the data alone. Judged on
    # plant_sim's linearization at the dihedral flown.
    judge = Judge()
    K = factory_gain(load_design_model())
    assert judge.gap(K, eta_deg) == pytest.approx(gap_before, rel=0.01)
    s, core, plant = _vehicle(eta_deg)
    np.testing.assert_array_equal(core.gain.K, K)  # a fresh vehicle flies the factory gain
    results = _learn(s, core, plant)
    assert [r.accepted for r in results] == [True], [r.reason for r in results]
    assert core.modes.mode is AutopilotMode.HOLD_LEARNED and core.gain_source == GAIN_LEARNED
    gap = judge.gap(core.gain.K, eta_deg)
    print(f"at {eta_deg} deg: gap {gap_before:.2e} -> {gap:.2e}")
    assert gap <= bar, gap
