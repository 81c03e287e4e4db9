"""The learning run's guards, each on its own: the steadiness judgement and the excursion stop."""

import math

import numpy as np
import pytest

from autopilot.boundary import Measurement
from autopilot.guards import EXCURSION_LOWPASS_S, MONITORED, ExcursionStop, SteadyGuard
from autopilot.settings import ControlSettings

H = 0.01


def _m(v_ft_s=68.0, eta_rad=0.0873, step=0):
    x = np.array([v_ft_s, 0.05, 40000.0, 0.05, 0.0, eta_rad, 0.0])
    return Measurement(step, int(step * H * 1e9), True, x, np.zeros(7), np.zeros(5), np.zeros(5))


def test_steady_needs_a_full_window_within_the_excitations_response():
    s = ControlSettings(steady_time_s=1.0, steady_blocks=2)
    g = SteadyGuard(s)
    quiet = np.zeros(len(MONITORED[1]))
    assert not g.verdict(s)[0]  # nothing seen yet
    for _ in range(100):
        g.add(quiet, H, exploring=False)
    assert g.verdict(s) == (True, "")
    rate = quiet.copy()
    rate[0] = 1.0  # alpha' far above what an excitation of 3e-8 rad/s would cause
    for _ in range(100):
        g.add(rate, H, exploring=False)
    ok, why = g.verdict(s)
    assert not ok and "alpha'" in why
    g.reset()
    assert not g.verdict(s)[0]


def test_the_response_is_learned_from_an_episodes_own_data():
    s = ControlSettings()
    g = SteadyGuard(s)
    before = g.response_per_rms.copy()
    g.episode_started()
    for _ in range(50):
        g.add(np.full(len(before), 2e-7), H, exploring=True)
    g.learn_response(1e-7)
    np.testing.assert_allclose(g.response_per_rms, 2.0, rtol=1e-12)
    g.episode_started()
    g.learn_response(1e-7)  # no data: the figures stay
    np.testing.assert_allclose(g.response_per_rms, 2.0, rtol=1e-12)


def test_the_excursion_stop_judges_the_low_passed_move_from_the_start():
    s = ControlSettings()
    stop = ExcursionStop()
    stop.episode_started()
    assert stop.check(s, stop.observe(_m(), H, True), True, H) is None  # the origin
    eta = 0.0873
    why = None
    for k in range(1, 400):  # the dihedral walks away at 0.05 rad/s
        eta += 0.05 * H
        why = stop.check(s, stop.observe(_m(eta_rad=eta, step=k), H, True), True, H)
        if why:
            break
    assert why is not None and why.startswith("dihedral moved 0.5")
    # the low-pass lags the walk: it trips after the reading passed 0.5 deg
    assert math.degrees(eta - 0.0873) > 0.5


def test_the_stop_keeps_a_margin_for_the_readings_noise():
    rng = np.random.default_rng(3)
    stop = ExcursionStop()
    sigma = 0.1  # ft/s of noise on V, estimated in the hold (not while exploring)
    for k in range(3000):
        stop.observe(_m(v_ft_s=68.0 + sigma * rng.standard_normal(), step=k), H, False)
    a = H / EXCURSION_LOWPASS_S
    expected = 3.0 * sigma * math.sqrt(2 * a / (2 - a))
    assert stop.margin(0, H) == pytest.approx(expected, rel=0.15)
    assert stop.margin(1, H) == pytest.approx(0.0, abs=1e-12)  # a noise-free dihedral
