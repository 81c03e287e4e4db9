"""A learning run by output error (IRL_METHOD 1) through the autopilot's core and the
plant's core in one loop: +w, quiet, -w; the fit applied only when its data support it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.baseline import factory_gain, load_design_model, with_model
from autopilot.boundary import burst_from_message, command_message, measurement_from_sensors
from autopilot.core import AutopilotCore
from autopilot.episode import AntitheticEpisode
from autopilot.parameters import ParameterStore
from autopilot.records import data_record
from autopilot.settings import control_settings
from hfa_bus import AutopilotMode, LearningPhase, PlantModel
from hfa_harness import offline
from hfa_harness.campaigns import Judge
from plant_sim.core import PlantConfig, PlantCore

WINDOW_S = 30.0
GAP_S = 5.0


def _vehicle(overrides: dict, scale: float = 0.01, seed: int = 0, model: bool = True,
             eta_deg: float = 5.0):
    values = ParameterStore().values()
    values.update({"IRL_METHOD": 1, "OE_WINDOW": WINDOW_S, "OE_GAP": GAP_S, **overrides})
    s = control_settings(values, seed=seed)
    if model:
        s = with_model(s, load_design_model())
    core = AutopilotCore(s)
    plant = PlantCore(PlantConfig(model=PlantModel.LINEAR, sensor_set="typical",
                                  sensor_scale=scale, seed=seed,
                                  eta0_rad=math.radians(eta_deg)))
    for _ in range(3000):
        offline.step(core, plant)
        if plant.step > 100 * (s.steady_time_s + 1) and core.steady()[0]:
            return core, plant
    raise AssertionError(f"never steady: {core.steady()}")


def _fly_run(core, plant, max_steps=20_000):
    eta0, dv, deta = plant.sim.x[5], 0.0, 0.0
    v0 = plant.sim.x[0]
    for _ in range(max_steps):
        if core.modes.mode is not AutopilotMode.LEARNING:
            return dv, deta
        offline.step(core, plant)
        dv = max(dv, abs(plant.sim.x[0] - v0) * 0.3048)
        deta = max(deta, math.degrees(abs(plant.sim.x[5] - eta0)))
    raise AssertionError("the run never ended")


def test_an_output_error_run_learns_a_near_optimal_gain_and_applies_it():
    # 1/1000 of typical: 30 s windows are enough (at 1/100 they predict 0.017: rejected).
    # The plant at 7 deg, the fit from the packaged 5 deg model: neither the start model
    # nor the gain in use (the factory gain, cost gap 8.3e-3 there) is the plant's, so a
    # fit that returned its start model would keep the gap. Measured: 8.3e-3 -> 6.9e-5
    # (predicted 3.3e-5, p90 9.4e-5); at 8 deg this excitation moves the dihedral 0.5 deg
    # and is stopped.
    gap_start = Judge().gap(factory_gain(load_design_model()), 7.0)
    assert 5e-3 < gap_start < 1e-2, gap_start
    core, plant = _vehicle({}, scale=1e-3, eta_deg=7.0)
    np.testing.assert_array_equal(core.gain.K, factory_gain(load_design_model()))
    assert core.start_learning().accepted
    assert isinstance(core.episode, AntitheticEpisode)
    assert "output error" in core.events[-1] and "+w 30 s" in core.events[-1]
    dv, deta = _fly_run(core, plant)
    r = core.last_result
    assert r is not None and r.accepted, (r.reason if r else None, core.events[-3:])
    assert core.modes.mode is AutopilotMode.HOLD_LEARNED and core.gain_source == "learned"
    gap = Judge().gap(core.gain.K, 7.0)
    assert gap <= 7e-4, gap  # measured 6.9e-5
    assert r.details["chi2_per_dof"] == pytest.approx(1.0, abs=0.05)
    assert gap <= r.details["predicted_gap_p90"] and r.details["predicted_gap"] <= 1e-2
    assert dv < 0.5 and deta < 0.5
    record = data_record(core.episode.data())
    assert record["method"] == "output_error"
    assert record["samples_per_window"] == round(WINDOW_S / 0.0025)
    assert record["n_missing_periods"] == 0 and record["derivative_rows"] == [0, 2]


def test_the_excitation_is_mirrored_period_by_period():
    core, _plant = _vehicle({})
    assert core.start_learning().accepted
    ep = core.episode
    plan = ep.settings.plan
    k0 = 1234
    ep.begin(k0)
    ep.begin(k0 + 7)  # once
    assert ep.step0 == k0
    plus = np.array([ep.exploration_at(k0 + k) for k in range(plan.window_steps)])
    minus = np.array([ep.exploration_at(k0 + plan.window_steps + plan.gap_steps + k)
                      for k in range(plan.window_steps)])
    quiet = np.array([ep.exploration_at(k0 + plan.window_steps + k)
                      for k in range(plan.gap_steps)])
    # the multisine's rms over a finite window of its 30 sines (0.88e-3 here)
    assert np.sqrt(np.mean(plus ** 2)) == pytest.approx(1e-3, rel=0.2)
    np.testing.assert_array_equal(minus, -plus)
    assert not quiet.any()


def test_output_error_is_refused_with_a_reason_where_it_cannot_run():
    values = ParameterStore().values()
    values.update({"IRL_METHOD": 1, "IRL_ALGO": 2})
    core = AutopilotCore(with_model(control_settings(values), load_design_model()))
    out = core.start_learning()
    assert not out.accepted and "IRL_ALGO 1" in out.reason
    values["IRL_ALGO"] = 1
    core = AutopilotCore(control_settings(values))  # no design model to start the fit
    out = core.start_learning()
    assert not out.accepted and "design model" in out.reason
    values.update({"OE_W_MIN": 6.0, "EXC_W_MAX": 5.0})
    core = AutopilotCore(with_model(control_settings(values), load_design_model()))
    out = core.start_learning()
    assert not out.accepted and "OE_W_MIN 6 rad/s is not below EXC_W_MAX 5" in out.reason


def test_a_lost_period_rejects_the_run_with_a_reason_and_keeps_the_gain():
    core, plant = _vehicle({})
    K_before = core.gain.K
    assert core.start_learning().accepted
    for i in range(20_000):
        if core.modes.mode is not AutopilotMode.LEARNING:
            break
        if i == 500:  # one Sensors sample never reaches the autopilot
            msg = plant.sensors()
            plant.apply_command(command_message(msg.step, msg.time_ns, core._u))
            plant.advance()
            continue
        offline.step(core, plant)
    r = core.last_result
    assert r is not None and not r.accepted and "sensor periods missing" in r.reason
    assert core.episode.phase is LearningPhase.REJECTED
    np.testing.assert_array_equal(core.gain.K, K_before)


def test_an_excitation_that_moves_the_aircraft_too_far_is_stopped():
    core, plant = _vehicle({"OE_EXC_RMS": 0.01})
    K_before = core.gain.K
    assert core.start_learning().accepted
    _fly_run(core, plant)
    assert core.episode.phase is LearningPhase.REJECTED
    assert "excitation stopped" in core.episode.reason
    np.testing.assert_array_equal(core.gain.K, K_before)


def test_the_excitation_waits_for_the_sub_samples_then_records_every_period():
    core, plant = _vehicle({})
    assert core.start_learning().accepted
    ep = core.episode

    def period(with_burst: bool):
        msg = plant.sensors()
        burst = burst_from_message(plant.burst()) if with_burst else None
        u = core.step(measurement_from_sensors(msg), burst)
        plant.apply_command(command_message(msg.step, msg.time_ns, u))
        plant.advance()

    for _ in range(3):  # a service's burst subscription not yet answered
        period(False)
        assert ep.step0 is None and not ep.exploration_at(plant.step).any()
    period(True)
    assert ep.step0 == plant.step - 1 and ep.exploration_at(ep.step0).any()
    period(True)
    period(False)  # one burst lost mid-window: that period's Sensors sample is kept
    rec = ep.recorder
    assert rec.n_sub == 4 and rec.filled[0, :2].all()
    assert rec.n_missing == 2 * rec.plan.window_steps - 2
    y = rec.y[0, 4:8]
    assert np.isnan(y[:3]).all() and np.isfinite(y[3, :7]).all()
