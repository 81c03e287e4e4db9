"""Noisy sensors (issue 15): the state-variable filters keep the IRL identity, the data's
halves decide whether a gain is supported, and an excitation that moves too far stops."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from autopilot.learning.algorithm1 import solve_policy_iteration
from autopilot.learning.augmented import lqr_pi
from autopilot.learning.confidence import NOT_SUPPORTED, halves, solve_with_confidence
from autopilot.learning.presets import ALGORITHM1, default_weights
from autopilot.learning.state_filters import StateVariableFilters

from .episodes import algorithm1_data
from .vfa import system


def test_filter_value_and_derivative_are_exact_for_a_sine():
    lam, w, h = 10.0, 3.0, 0.0025
    f = StateVariableFilters(1, lam)
    f.reset([0.0])
    t = np.arange(0.0, 8.0, h)
    for tk in t[1:]:
        f.step([math.sin(w * tk)], h)
    # F(jw) = (lam / (jw + lam))^2 applied to sin(w t), in steady state
    g = (lam / (1j * w + lam)) ** 2
    tf = t[-1]
    expected = abs(g) * math.sin(w * tf + np.angle(g))
    expected_dot = abs(g) * w * math.cos(w * tf + np.angle(g))
    assert abs(f.value[0] - expected) < 1e-5
    assert abs(f.derivative[0] - expected_dot) < 1e-4


def test_filtered_signals_of_a_linear_system_obey_the_same_dynamics():
    # x' = a x + b u: filter x and u with the same F; then (F x)' = a (F x) + b (F u).
    a, b, h, lam = -0.7, 2.0, 0.0025, 10.0
    f = StateVariableFilters(2, lam)
    f.reset([0.0, 0.0])
    def u(t):
        return math.sin(0.9 * t) + 0.3 * math.sin(7.0 * t)

    x, worst, n = 0.0, 0.0, 10
    for k in range(4000):
        t = k * h
        for j in range(n):  # RK4 of the plant, input linear between the samples (FOH)
            dt = h / n
            ua, ub = u(t) + (u(t + h) - u(t)) * j / n, u(t) + (u(t + h) - u(t)) * (j + 1) / n
            um = 0.5 * (ua + ub)
            k1 = a * x + b * ua
            k2 = a * (x + 0.5 * dt * k1) + b * um
            k3 = a * (x + 0.5 * dt * k2) + b * um
            k4 = a * (x + dt * k3) + b * ub
            x += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        f.step([x, u(t + h)], h)
        if k > 2000:
            worst = max(worst, abs(f.derivative[0] - (a * f.value[0] + b * f.value[1])))
    assert worst < 1e-5 * max(1.0, abs(f.value[0]))


def _data_for_halves_test():
    s = system()
    Q, R = default_weights()
    K0 = lqr_pi(s, Q, 100 * R)[0]
    return algorithm1_data(s, K0, ALGORITHM1, 1), Q, R, K0


def test_a_gain_whose_halves_agree_is_kept_and_one_whose_halves_disagree_is_not():
    data, Q, R, K0 = _data_for_halves_test()
    good = solve_with_confidence(data, Q, R, K0)
    assert good.accepted, good.reason
    first, second = halves(data)
    assert first.n_intervals + second.n_intervals == data.n_intervals
    # Corrupt the odd intervals' regressors (as large noise would): the halves now disagree.
    rng = np.random.default_rng(2)
    corrupted = data.I_zz_distinct.copy()
    corrupted[1::2] *= 1.0 + 0.5 * rng.standard_normal(corrupted[1::2].shape)
    mixed = dataclasses.replace(data, I_zz_distinct=corrupted)
    np.testing.assert_array_equal(halves(mixed)[0].I_zz_distinct, first.I_zz_distinct)
    whole = solve_policy_iteration(mixed, Q, R, K0)
    checked = solve_with_confidence(mixed, Q, R, K0)
    assert not checked.accepted and checked.reason_code in (NOT_SUPPORTED, whole.reason_code)
    if whole.accepted:  # the usual checks passed: only the halves catch it
        assert checked.reason_code == NOT_SUPPORTED and "halves differ" in checked.reason
