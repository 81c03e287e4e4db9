"""Every learning method through the same conformance checks; the registry and plugins."""

import pickle

import numpy as np
import pytest

from autopilot import methods
from autopilot.baseline import load_design_model, with_model
from autopilot.core import AutopilotCore
from autopilot.parameters import ParameterStore
from autopilot.settings import METHOD_IRL, METHOD_OE, control_settings
from hfa_bus import AutopilotMode, LearningPhase
from hfa_harness import offline
from plant_sim.core import PlantConfig, PlantCore
from tests.integration.services.toy_method import ToyLeastSquares

TOY = 7
CASES = {  # (IRL_METHOD, IRL_ALGO, parameters that keep the episode short)
    "irl-1": (METHOD_IRL, 1, {"IRL_WINDOW": 4.0}),
    "irl-2": (METHOD_IRL, 2, {"IRL_A2_WINDOW": 4.0}),
    "output-error": (METHOD_OE, 1, {"OE_WINDOW": 10.0, "OE_GAP": 0.0}),
    "toy": (TOY, 1, {"IRL_WINDOW": 4.0}),
}


@pytest.fixture(scope="module", autouse=True)
def _toy():
    methods.register(TOY, ToyLeastSquares())
    yield
    methods.unregister(TOY)


def _flying_core(number, algorithm, values):
    v = ParameterStore(definitions=methods.parameter_definitions()).values()
    v.update(values, IRL_METHOD=number, IRL_ALGO=algorithm)
    core = AutopilotCore(with_model(control_settings(v), load_design_model()))
    plant = PlantCore(PlantConfig(measurement="full" if algorithm == 1 else "output"))
    for _ in range(1200):  # 12 s: steady
        offline.advance(core, plant)
    return core, plant


@pytest.mark.parametrize("case", CASES)
def test_each_method_flies_an_episode_and_hands_a_picklable_job(case):
    number, algorithm, values = CASES[case]
    core, plant = _flying_core(number, algorithm, values)
    assert core.start_learning().accepted, core.steady()
    ep = core.episode
    for attr in ("phase", "progress", "settings", "data", "finish", "abort"):
        assert hasattr(ep, attr), attr
    assert ep.phase is LearningPhase.EXCITATION and isinstance(ep.settings.seed, int)
    w = core.run.method.exploration(ep, offline_measurement(plant))
    assert np.shape(w) == (2,) and np.all(np.isfinite(w))
    job = None
    for _ in range(3000):
        offline.advance(core, plant)
        job = core.pending_solve()
        if job is not None:
            break
    assert job is not None, f"{case}: the episode never completed"
    assert isinstance(job, methods.SolveJob) and job.K0.shape == core.K0.shape
    pickle.loads(pickle.dumps(job))  # the solver process gets it by reference


def offline_measurement(plant):
    from autopilot.boundary import measurement_from_sensors
    return measurement_from_sensors(plant.sensors())


def test_a_refusal_is_said_before_anything_flies():
    core, _ = _flying_core(METHOD_OE, 2, {})
    out = core.start_learning()
    assert not out.accepted and "learns on full state" in out.reason
    assert core.modes.mode is not AutopilotMode.LEARNING


def test_the_registry_refuses_what_is_not_a_method_and_numbers_in_use():
    with pytest.raises(ValueError, match="already"):
        methods.register(METHOD_OE, ToyLeastSquares())
    with pytest.raises(TypeError, match="interface"):
        methods.register(50, object())
    with pytest.raises(ValueError, match="built in"):
        methods.unregister(METHOD_IRL)
    with pytest.raises(ValueError, match="package.module:attribute"):
        methods.load_plugin("no_colon")


def test_irl_method_admits_the_registered_numbers_only():
    store = ParameterStore(definitions=methods.parameter_definitions())
    assert store.set("IRL_METHOD", TOY).ok
    assert not store.set("IRL_METHOD", TOY + 1).ok
    assert not ParameterStore().set("IRL_METHOD", TOY).ok  # the table's own range


def test_entry_points_register_their_methods():
    class _EP:
        value = "tests.integration.services.toy_method:ToyLeastSquares"

    methods.unregister(TOY)
    assert methods.load_entry_points([_EP()]) == [TOY]
    assert methods.method(TOY).name == "toy least squares"
