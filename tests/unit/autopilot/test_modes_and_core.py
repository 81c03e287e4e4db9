"""The autopilot's pure mode machine and control core (issue 4)."""

from __future__ import annotations

import math

import numpy as np

from autopilot.boundary import command_message, measurement_from_sensors
from autopilot.core import AutopilotCore
from autopilot.modes import ModeMachine
from autopilot.settings import ControlSettings
from hfa_bus import AutopilotMode, MeasurementMode
from plant_sim.boundary import command_to_imperial, sensors_message
from plant_sim.simulate import NonlinearPlant
from plant_sim.trim import trim_at


def test_learning_is_refused_without_a_plant_and_while_not_steady():
    mm = ModeMachine()
    out = mm.request_learning(steady=True)
    assert not out.accepted and "no plant" in out.reason
    mm.sensors_ok()
    assert mm.mode is AutopilotMode.HOLD
    out = mm.request_learning(steady=False, steady_reason="airspeed error 2 ft/s")
    assert not out.accepted and "not steady" in out.reason
    assert mm.mode is AutopilotMode.HOLD


def test_rejected_learning_returns_to_the_previous_mode_and_accepted_goes_to_learned_hold():
    mm = ModeMachine()
    mm.sensors_ok()
    assert mm.request_learning(steady=True).accepted
    mm.learning_finished(applied=False)
    assert mm.mode is AutopilotMode.HOLD
    assert mm.request_learning(steady=True).accepted
    mm.learning_finished(applied=True)
    assert mm.mode is AutopilotMode.HOLD_LEARNED
    mm.sensors_lost()
    assert mm.mode is AutopilotMode.FAILSAFE
    mm.sensors_ok()
    assert mm.mode is AutopilotMode.HOLD_LEARNED


def _make_steady(core):
    """A full steady window of samples at rest (what 10 s of steady flight gives)."""
    for _ in range(1001):
        core.steady_guard.monitor.add(np.zeros(len(core.steady_guard.monitor.signals)), 0.01)


def _fly(core, plant, steps):
    for k in range(steps):
        msg = sensors_message(k, k * 10_000_000, MeasurementMode.FULL_STATE, plant.x,
                              plant.x_dot, plant.u, plant.u_rate)
        u = core.step(measurement_from_sensors(msg))
        plant.set_command(command_to_imperial(command_message(k, msg.time_ns, u)))
        plant.advance(0.01)


def test_core_holds_trim_bumplessly_and_answers_every_step():
    tp = trim_at(math.radians(5.0))
    plant = NonlinearPlant(tp.x, tp.u, command_ramp_s=0.01)
    core = AutopilotCore(ControlSettings())
    _fly(core, plant, 300)
    assert not core.steady()[0]  # the steady window (10 s) is not full yet
    _fly(core, plant, 800)
    assert core.modes.mode is AutopilotMode.HOLD
    assert abs(plant.x[0] - 68.0) < 1e-6
    np.testing.assert_allclose(plant.u, tp.u, atol=1e-9)
    assert core.steady()[0]


def test_bad_setpoints_are_refused_and_change_nothing():
    core = AutopilotCore(ControlSettings())
    for bad in (math.nan, math.inf, 10.0, 500.0):
        out = core.set_setpoint(bad)
        assert not out.accepted and out.reason
    assert core.setpoint_ft_s == 68.0


def test_k0_holds_only_the_trim_speed_until_a_learned_or_baseline_gain_flies():
    # Without a model there is no factory gain: K0 is the gain in use.
    core = AutopilotCore(ControlSettings(baseline_K=np.zeros((2, 8))))
    assert core.gain_source == "K0"
    out = core.set_setpoint(73.0)
    assert not out.accepted and "learn first" in out.reason and len(out.reason) <= 50
    assert core.setpoint_ft_s == 68.0
    core.modes.sensors_ok()
    assert core.request_baseline().accepted
    assert core.set_setpoint(73.0).accepted and core.setpoint_ft_s == 73.0
    learned = AutopilotCore(ControlSettings(), learned_K=np.ones((2, 8)))
    assert learned.set_setpoint(73.0).accepted
    factory = AutopilotCore(ControlSettings(factory_K=np.ones((2, 8))))
    assert factory.gain_source == "factory" and factory.set_setpoint(73.0).accepted


def test_non_finite_measurements_hold_the_last_good_command():
    tp = trim_at(math.radians(5.0))
    plant = NonlinearPlant(tp.x, tp.u, command_ramp_s=0.01)
    core = AutopilotCore(ControlSettings())
    _fly(core, plant, 10)
    good = core.step(measurement_from_sensors(sensors_message(
        10, 100_000_000, MeasurementMode.FULL_STATE, plant.x, plant.x_dot, plant.u,
        plant.u_rate)))
    x_bad = plant.x.copy()
    x_bad[1] = math.nan
    held = core.step(measurement_from_sensors(sensors_message(
        11, 110_000_000, MeasurementMode.FULL_STATE, x_bad, plant.x_dot, plant.u,
        plant.u_rate)))
    np.testing.assert_array_equal(held, good)


def test_baseline_needs_a_model_and_a_rejection_keeps_the_gain():
    from autopilot.learning.results import LearningResult

    core = AutopilotCore(ControlSettings())
    assert not core.request_baseline().accepted
    K_before = core.gain.K
    bad = LearningResult(accepted=False, reason="rank 35/42", reason_code="rank", K=None,
                         P=None, iterations=0, converged=False)
    core.modes.sensors_ok()
    _make_steady(core)
    assert core.start_learning().accepted
    core.episode.phase = core.episode.phase.SOLVING
    assert not core.finish_learning(bad)
    np.testing.assert_array_equal(core.gain.K, K_before)
    assert core.modes.mode is AutopilotMode.HOLD


def test_episode_records_are_strict_json_even_for_a_rejected_result(tmp_path):
    import json

    from autopilot.records import jsonable
    from autopilot.state_store import StateStore

    record = jsonable({"residual": float("nan"), "cond": float("inf"),
                       "K": np.array([[1.0, np.nan]]), "n": np.int64(3)})
    assert record == {"residual": None, "cond": None, "K": [[1.0, None]], "n": 3}
    StateStore(tmp_path).save("last_episode", record)
    assert json.loads((tmp_path / "last_episode.json").read_text())["K"] == [[1.0, None]]


def test_initial_gain_parameters_reach_the_core_and_learned_gain_outputs_do_not(tmp_path):
    from autopilot.app import build_autopilot
    from hfa_bus import MemoryNetwork

    app = build_autopilot(MemoryNetwork().bus(), "vfa1", tmp_path)
    core = app.service.core
    factory = core.gain.K
    assert core.gain_source == "factory"
    assert app.params.set("IRL_K0_I0", 0.004).ok and app.params.set("IRL_K0_H1", 7e-4).ok
    np.testing.assert_allclose(core.K0[0, -1], 0.004, rtol=1e-6)
    np.testing.assert_allclose(core.K0[1, 2], 7e-4, rtol=1e-6)  # on h'
    np.testing.assert_array_equal(core.gain.K, factory)  # K0 is for the paper's protocol
    before = core.gain.K
    assert app.params.set_internal("IRL_K0_0", 5.0).ok  # a learned-gain output
    np.testing.assert_array_equal(core.gain.K, before)
    app.close()


def test_a_result_whose_data_say_it_is_worse_than_the_gain_in_use_is_not_applied():
    from autopilot.gains import worse_than_in_use
    from autopilot.learning.results import LearningResult

    def result(p_traces):
        Ps = tuple(np.eye(7) * t / 7 for t in p_traces)
        return LearningResult(accepted=True, reason=None, reason_code="", K=np.ones((2, 8)),
                              P=Ps[-1], iterations=len(Ps), converged=True, P_history=Ps)

    assert worse_than_in_use(result([10.0, 8.0, 7.5])).accepted  # monotone: applied
    bad = worse_than_in_use(result([10.0, 9.0, 12.0]))
    assert not bad.accepted and bad.reason_code == "not_better" and "no better" in bad.reason
    core = AutopilotCore(ControlSettings())
    core.modes.sensors_ok()
    _make_steady(core)
    assert core.start_learning().accepted
    core.episode.phase = core.episode.phase.SOLVING
    K_before = core.gain.K
    assert not core.finish_learning(result([10.0, 9.0, 12.0]))
    np.testing.assert_array_equal(core.gain.K, K_before)
