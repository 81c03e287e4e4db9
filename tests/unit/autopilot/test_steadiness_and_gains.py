"""Issue 11, pure parts: the steadiness check, the slewed speed reference, the gains a
vehicle starts with, the paper's K0 protocol, and stored gains from before the altitude
was kept. No bus, no clock: the core and the plant core stepped in a loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from autopilot.baseline import FACTORY_Q_DIAG, factory_gain, load_design_model, with_model
from autopilot.core import AutopilotCore
from autopilot.gains import GAIN_FACTORY, GAIN_K0, GAIN_LEARNED, initial_gain
from autopilot.guards import EXCURSION_LOWPASS_S
from autopilot.learning.augmented import augment, is_stabilizing, relative_cost_gap
from autopilot.parameters import ParameterStore
from autopilot.records import load_learned_gain
from autopilot.settings import ControlSettings, control_settings
from autopilot.state_store import StateStore
from autopilot.steadiness import SteadinessMonitor, SteadySignal
from hfa_bus import AutopilotMode
from hfa_harness import offline
from plant_sim.core import PlantConfig, PlantCore
from plant_sim.linearize import design_model


def _monitor(limit=1e-3, blocks=1):
    return SteadinessMonitor((SteadySignal("x", limit, "u"), SteadySignal("y", limit, "u")),
                             window_s=1.0, step_s=0.01, blocks=blocks)


def test_a_noisy_signal_with_zero_mean_is_steady_and_a_drift_is_not():
    rng = np.random.default_rng(1)
    m = _monitor()
    for _ in range(100):
        m.add((0.05 * rng.standard_normal(), 0.0))  # noise 50x the limit, mean zero
    assert m.verdict() == (True, "")
    for k in range(100):
        m.add((0.0, 2e-3 + 1e-6 * k))  # a smooth offset twice the limit
    ok, why = m.verdict()
    assert not ok and why.startswith("y 0.002")


def test_a_slow_oscillation_passing_zero_is_caught_by_the_blocks():
    # Near a turning point the mean of the rate is small over one short window; the
    # block check sees the rate before and after it.
    t = np.arange(100) * 0.01
    rate = 5e-3 * np.sin(2 * np.pi * (t - 0.5) / 4.0)  # crosses zero in the middle
    single, blocks = _monitor(), _monitor(blocks=5)
    for r in rate:
        single.add((r, 0.0))
        blocks.add((r, 0.0))
    assert single.verdict()[0] and not blocks.verdict()[0]


def _ar1(rng, n, phi, std):
    """Zero-mean AR(1) noise of stationary std ``std``: correlated like filtered noise."""
    x = np.empty(n)
    x[0] = std * rng.standard_normal()
    e = std * math.sqrt(1 - phi * phi) * rng.standard_normal(n)
    for k in range(1, n):
        x[k] = phi * x[k - 1] + e[k]
    return x


def test_correlated_noise_is_steady_and_an_offset_in_it_is_not():
    # Filtered noise (correlation time 0.1 s at 100 Hz, the autopilot's 10 s window of five
    # 2 s blocks): a block's mean scatters about 4.5x more than std / sqrt(N) says. The
    # batch-means error (0.4 s stretches) follows it; the naive one called such an
    # aircraft unsteady in most windows.
    rng = np.random.default_rng(3)
    m = SteadinessMonitor((SteadySignal("x", 1e-6, "u"),), window_s=10.0, step_s=0.01,
                          blocks=5)
    phi = math.exp(-0.01 / 0.1)
    steady = 0
    for _ in range(40):
        for v in _ar1(rng, 1000, phi, 0.05):
            m.add((v,))
        steady += m.verdict()[0]
    assert steady >= 34
    for v in 0.05 + _ar1(rng, 1000, phi, 0.05):  # an offset of the noise's size
        m.add((v,))
    ok, why = m.verdict()
    assert not ok and why.startswith("x 0.0")


def test_on_noisy_sensors_a_steady_aircraft_is_steady_and_a_transient_is_caught():
    # Measured before the batch-means error: on typical sensors and on 1/100 of them the
    # vehicle was steady 0 % of 60 s of level flight. A speed change leaves slow modes
    # larger than that noise, which must still keep learning back.
    for scale in (1.0, 0.01):
        core = AutopilotCore(_settings())
        plant = PlantCore(PlantConfig(sensor_set="typical", sensor_scale=scale, seed=0))
        _fly(core, plant, 12.0)
        verdicts = []
        for _ in range(20):
            _fly(core, plant, 0.5)
            verdicts.append(core.steady()[0])
        assert sum(verdicts) >= 15, (scale, verdicts)
    # 1/100 of typical: the slow modes after +1 ft/s stand above the noise for minutes
    # (at typical the noise covers them after about 30 s; at 1/10 after 100 s)
    core.set_setpoint(69.0)
    verdicts = []
    for _ in range(30):
        _fly(core, plant, 1.0)
        verdicts.append(core.steady())
    assert not any(ok for ok, _ in verdicts), verdicts


def test_noisy_samples_do_not_stop_an_excitation():
    # Typical sensors, seed 2: single pitot samples (0.1 m/s rms) 0.54 m/s from the start
    # stopped the run ("airspeed moved") while the airspeed moved 0.01 m/s. The stop now
    # sees V and the dihedral through a 0.25 s low-pass.
    core = AutopilotCore(_settings())
    plant = PlantCore(PlantConfig(sensor_set="typical", sensor_scale=1.0, seed=2))
    _fly(core, plant, 11.0)
    for _ in range(40):  # until steady (the noise's 2 s means of e scatter: 3 sigma)
        _fly(core, plant, 0.5)
        if core.steady()[0]:
            break
    assert core.start_learning().accepted
    v0 = plant.sim.x[0]
    worst = 0.0
    for _ in range(2500):
        offline.step(core, plant)
        worst = max(worst, abs(plant.sim.x[0] - v0) * 0.3048)
        if core.modes.mode is not AutopilotMode.LEARNING:
            break
    assert worst < 0.1
    assert core.episode.reason is not None
    assert "excitation stopped" not in (core.episode.reason or "")


def test_the_excursion_stop_keeps_a_margin_for_the_readings_noise():
    # The stop judges low-passed readings; their noise (typical's dihedral encoder, 2 mrad)
    # could let the aircraft pass the limit, so the limit is lowered by 3 sigma of the
    # difference of two low-passed readings: 3 * 2 mrad * sqrt(2 a / (2 - a)), a = h / tau
    # (0.069 deg); noise-free, none. The noise is estimated in the hold, from the readings.
    h = 0.01
    a = h / EXCURSION_LOWPASS_S
    expected = 3.0 * 2e-3 * math.sqrt(2 * a / (2 - a))
    for sensors, want in (("typical", expected), ("ideal", 0.0)):
        core = AutopilotCore(_settings())
        plant = PlantCore(PlantConfig(sensor_set=sensors, sensor_scale=1.0, seed=4))
        _fly(core, plant, 20.0)
        got = core.excursion.margin(1, h)
        assert got == pytest.approx(want, rel=0.1, abs=1e-6), (sensors, got, want)
        if sensors == "typical":  # the airspeed's: 0.1 m/s pitot
            assert core.excursion.margin(0, h) * 0.3048 == pytest.approx(
                3.0 * 0.1 * math.sqrt(2 * a / (2 - a)), rel=0.15)


def test_the_window_must_be_full_and_a_non_finite_sample_restarts_it():
    m = _monitor()
    for _ in range(99):
        m.add((0.0, 0.0))
    assert not m.verdict()[0] and m.verdict()[1].startswith("steady ")
    m.add((0.0, 0.0))
    assert m.verdict()[0]
    m.add((math.nan, 0.0))
    assert not m.verdict()[0]


def _fly(core, plant, seconds):
    offline.fly(core, plant, seconds)


def _settings(**values):
    v = ParameterStore().values()
    v.update(values)
    return with_model(control_settings(v), load_design_model())


def test_a_fresh_vehicle_flies_the_factory_gain_and_follows_a_speed_change_at_once():
    s = _settings()
    core = AutopilotCore(s)
    assert core.gain_source == GAIN_FACTORY
    np.testing.assert_allclose(core.gain.K, factory_gain(load_design_model()))
    plant = PlantCore(PlantConfig())
    _fly(core, plant, 2.0)
    target = 22.23 / 0.3048
    assert core.set_setpoint(target).accepted
    _fly(core, plant, 3.0)  # the reference slews at AS_SLEW (0.2 m/s^2), not a step
    assert core.reference_ft_s < target - 0.5 / 0.3048
    _fly(core, plant, 27.0)
    assert abs(plant.sim.x[0] - target) * 0.3048 < 0.1
    assert plant.resets_on_divergence == 0


def test_the_factory_gain_is_stabilizing_over_0_to_18_deg():
    K = factory_gain(load_design_model())
    assert FACTORY_Q_DIAG == tuple(ParameterStore().get(f"LQR_Q_{n}") for n in
                                   ("V", "ALPHA", "H", "THETA", "Q", "ETA", "ETADOT", "EI"))
    stable = [e for e in range(0, 25)
              if is_stabilizing(augment(*design_model(math.radians(e)).control_model), K)]
    assert stable[:19] == list(range(19))


def test_k0_alone_holds_trim_speed_only_and_its_integral_form_is_not_stabilizing():
    s = ControlSettings()  # no model: no factory gain
    core = AutopilotCore(s)
    assert core.gain_source == GAIN_K0
    assert not core.set_setpoint(70.0).accepted
    system = augment(*design_model(math.radians(5.0)).control_model)
    K0 = initial_gain(s)
    assert is_stabilizing(system, K0)  # integral action plus climb-rate damping
    K0[1, 2] = 0.0
    assert not is_stabilizing(system, K0)  # integral action alone: altitude mode unstable


@pytest.mark.parametrize("seed", range(10))
def test_the_papers_protocol_from_k0_meets_the_learning_bars(seed):
    # The learning issue's bars for a first run from K0 at 5 deg (10 seeds): cost gap of the
    # run's result (episode from K0, then one refinement). K0 is far from the optimum (gap
    # 683); measured after the run 5.4e-13..3.1e-11 over the 10 seeds with this preset (a
    # tiny excitation over a long window: K0's slow loop lets the state wander, and the
    # nonlinearity error grows with the excitation); the bar is 10x the worst.
    s = dataclasses.replace(_settings(IRL_FROM_K0=1, IRL_REFINE=1, IRL_WINDOW=41.6,
                                      EXC_RMS=1e-8), seed=seed)
    core = AutopilotCore(s)
    plant = PlantCore(PlantConfig())
    _fly(core, plant, s.steady_time_s + 1.0)
    system = augment(*design_model(math.radians(5.0)).control_model)
    Q, R = np.diag(s.q_diag), np.diag(s.r_diag)
    assert core.start_learning().accepted
    np.testing.assert_array_equal(core.gain_in_use(), core.K0)  # the first episode flies K0
    gap_k0 = relative_cost_gap(system, core.gain_in_use(), Q, R)
    assert gap_k0 > 100.0, gap_k0  # 683: the run starts far from the optimum
    for _ in range(400):
        _fly(core, plant, 1.0)
        if core.modes.mode is not AutopilotMode.LEARNING:
            break
    assert core.modes.mode is AutopilotMode.HOLD_LEARNED, core.events
    assert sum("applied" in e for e in core.events) == 2, core.events  # learned, then refined
    gap = relative_cost_gap(system, core.gain.K, Q, R)
    assert gap <= 3e-10, gap  # measured 5.4e-13..3.1e-11


def test_a_gain_stored_before_the_altitude_was_kept_flies_unchanged(tmp_path):
    store = StateStore(tmp_path)
    old = np.arange(14, dtype=float).reshape(2, 7)
    store.save("learned_gain", {"algorithm": 1, "K": old.tolist()})
    K = load_learned_gain(store, 1, 8)
    assert K.shape == (2, 8) and np.all(K[:, 2] == 0.0)
    np.testing.assert_array_equal(np.delete(K, 2, axis=1), old)


def test_an_unusable_stored_gain_is_kept_on_disk_and_not_flown(tmp_path):
    store = StateStore(tmp_path)
    store.save("learned_gain", {"algorithm": 1, "K": [[1.0, 2.0], [3.0, 4.0]]})
    assert load_learned_gain(store, 1, 8) is None
    kept = store.load("learned_gain-2x2").data
    assert kept["K"] == [[1.0, 2.0], [3.0, 4.0]]


def test_a_stored_learned_gain_is_flown_as_learned_and_speed_changes_are_allowed():
    core = AutopilotCore(_settings(), learned_K=np.ones((2, 8)))
    assert core.gain_source == GAIN_LEARNED and core.modes.has_learned_gain
    np.testing.assert_array_equal(core.gain_in_use(), np.ones((2, 8)))


@pytest.mark.parametrize("scale", [1.0, 0.1])
def test_on_typical_sensors_the_vehicle_flies_and_never_takes_a_worse_gain(scale):
    # Measured (docs/learning/noisy-sensors.md): at typical noise and at 1/10 of it
    # the learning starts and is rejected (the data do not determine the gain): with seed 4
    # at both scales the noise makes the data's P_0 indefinite (min eigenvalue -393 and
    # -373 of 4.8e3), so the solve says K0 (the gain flown) is not stabilizing. The gain
    # in use (the factory gain) stays and the aircraft keeps flying.
    core = AutopilotCore(_settings())
    plant = PlantCore(PlantConfig(sensor_set="typical", sensor_scale=scale, seed=4))
    before = core.gain.K
    _fly(core, plant, 12.0)
    outcome = core.start_learning()
    assert outcome.accepted, outcome.reason
    _fly(core, plant, 40.0)
    assert plant.resets_on_divergence == 0
    assert abs(plant.sim.x[0] - 68.0) * 0.3048 < 0.5
    assert core.modes.mode is AutopilotMode.HOLD
    r = core.last_result
    assert r is not None and not r.accepted and r.reason_code == "k0_not_stabilizing", r
    assert r.reason.startswith("the data show K0 is not stabilizing: P_0 is not positive "
                               "semidefinite"), r.reason
    assert core.gain_source == GAIN_FACTORY
    np.testing.assert_array_equal(core.gain.K, before)


def test_an_excitation_that_moves_the_dihedral_too_far_is_stopped_and_changes_nothing():
    core = AutopilotCore(_settings(EXC_RMS=0.02, EXC_W_MIN=0.2))
    plant = PlantCore(PlantConfig())
    before = core.gain.K
    _fly(core, plant, 11.0)
    assert core.start_learning().accepted
    _fly(core, plant, 30.0)
    assert core.modes.mode is AutopilotMode.HOLD and core.episode.phase.name == "REJECTED"
    assert "excitation stopped" in core.episode.reason
    assert any("excitation stopped" in e for e in core.events)
    np.testing.assert_array_equal(core.gain.K, before)
    assert plant.resets_on_divergence == 0
