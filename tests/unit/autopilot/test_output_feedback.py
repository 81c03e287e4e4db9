"""Algorithm 2 in the autopilot: rate-driven filters, sub-sample integration, and a learning
run through the core on the NONLINEAR plant (issue 4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.baseline import cost_gap, load_design_model, with_model
from autopilot.boundary import burst_from_message, command_message, measurement_from_sensors
from autopilot.core import AutopilotCore
from autopilot.learning.algorithm1 import solve_policy_iteration
from autopilot.learning.algorithm2 import (
    ParameterizationFilters,
    RateDrivenFilters,
)
from autopilot.learning.quadrature import running_weights
from autopilot.parameters import ParameterStore
from autopilot.settings import FILTER_REALIZATION, control_settings
from hfa_bus import AutopilotMode, MeasurementMode
from plant_sim.core import PlantConfig, PlantCore


@pytest.mark.parametrize("n", [3, 4, 8])
def test_running_weights_integrate_cubics_exactly(n):
    t = np.arange(n + 1, dtype=float)
    W = running_weights(n)
    for k in range(4):
        np.testing.assert_allclose(W @ t**k, t[1:] ** (k + 1) / (k + 1), rtol=1e-12,
                                   atol=1e-12)


def test_running_weights_are_fourth_order():
    errors = []
    for h in (0.02, 0.01):
        t = np.arange(5) * h
        errors.append(np.max(np.abs(h * running_weights(4) @ np.cos(7 * t)
                                    - np.sin(7 * t[1:]) / 7)))
    assert 2**4 * 0.8 < errors[0] / errors[1] < 2**6  # local O(h^5), four intervals


def test_rate_driven_filters_equal_the_derivative_of_the_signal_filters():
    # From rest, filtering the rates gives zeta' of filtering the signals (eq. (33)).
    h = 1e-3
    t = np.arange(0, 6.0, h)
    envelope = (1 - np.cos(np.minimum(t, 1.0) * np.pi)) / 2  # smooth start from rest
    u = np.column_stack([envelope * np.sin(2 * t), envelope * np.cos(3 * t) - envelope])
    y = envelope * np.sin(1.3 * t + 0.4) * 0.7
    du, dy = np.gradient(u, h, axis=0), np.gradient(y, h)
    signal = ParameterizationFilters(6, 2, 1, -5.0, FILTER_REALIZATION)
    rates = RateDrivenFilters(6, 2, 1, -5.0, FILTER_REALIZATION)
    signal.reset(np.zeros(2), [0.0])
    rates.reset()
    for k in range(1, len(t)):
        signal.step(u[k], [y[k]], h)
        rates.step(du[k], [dy[k]], h)
    expected = signal.z_bar(0.0)
    np.testing.assert_allclose(rates.z_bar(0.0), expected, atol=2e-5 * np.abs(expected).max())


def _fly_learning(seed: int):
    """One Algorithm 2 learning run with the default parameters, core + plant, no bus."""
    values = ParameterStore().values()
    values["IRL_ALGO"] = 2
    settings = with_model(control_settings(values, seed=seed), load_design_model())
    core = AutopilotCore(settings)
    plant = PlantCore(PlantConfig(measurement=MeasurementMode.OUTPUT_ONLY))
    started, results = False, []
    window = settings.window_s * core.stages + 5.0 * core.stages
    start_s = settings.steady_time_s + 1.0  # one steady window of flight first
    for k in range(int((start_s + window) / 0.01)):
        msg = plant.sensors()
        burst = burst_from_message(plant.burst()) if k else None
        u = core.step(measurement_from_sensors(msg), burst)
        plant.apply_command(command_message(msg.step, msg.time_ns, u))
        plant.advance()
        if not started and k * 0.01 >= start_s:
            assert core.start_learning().accepted
            started = True
        job = core.pending_solve()
        if job is not None:
            results.append(solve_policy_iteration(job.data, job.Q, job.R, job.K0))
            core.finish_learning(results[-1])
        if results and core.modes.mode is not AutopilotMode.LEARNING:
            break
    assert plant.resets_on_divergence == 0
    return core, results, settings


def test_algorithm2_learns_through_the_core_on_the_nonlinear_plant_from_v_and_actuators():
    # The bar of the learning issue (Algorithm 2, nonlinear plant): stabilizing, cost within
    # 1e-2 of the optimum in the median; the gain is judged on plant_sim's linearization.
    # The run starts from Algorithm 2's factory gain K_lqr M_bar, 0.264 off the optimum of
    # its own cost (its Q_bar, its 6-state design model): a learner that kept it fails.
    dm = load_design_model()
    gaps = []
    for seed in range(3):
        core, results, s = _fly_learning(seed)
        assert core.modes.mode is AutopilotMode.HOLD_LEARNED, [r.reason for r in results]
        assert results[-1].accepted, results[-1].reason
        if seed == 0:
            gap_start = cost_gap(dm, results[-1].K_history[0], s)
            assert gap_start > 0.1, gap_start  # 0.264: the gain the run started from
        gap = cost_gap(dm, core.gain.K, s)
        assert math.isfinite(gap), f"seed {seed}: accepted but not stabilizing"
        gaps.append(gap)
    print("Algorithm 2 through the core, nonlinear plant: cost gaps",
          " ".join(f"{g:.2e}" for g in gaps))
    assert np.median(gaps) <= 1e-2
    assert max(gaps) <= 2e-4  # measured 4.4e-6, 8.2e-6, 2.0e-5 (seeds 1, 0, 2)
