"""Output error as a learning run (autopilot/learning/antithetic.py): the plan, the readings
of a period, the noise estimate, the solve's verdicts on known linear data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.baseline import load_design_model
from autopilot.learning import antithetic as at
from autopilot.learning import output_error as oe
from autopilot.learning.augmented import augment, lqr_pi, relative_cost_gap

H = 0.0025
N_SUB = 4
DERIV = (0, 2)
TYPICAL_MISSING = (1 << 1) | (1 << 4) | (1 << 6)  # alpha', q', eta_dot' not measured
STD = np.array([3e-3, 2e-5, 1.6e-2, 2e-5, 2e-5, 2e-5, 2e-5, 7e-4, 3e-3])  # 1/100 typical, ft
Q = np.diag((1.0, 1.0, 0.3, 1.0, 1.0, 1.0, 1.0, 1.0))
R = np.diag((100.0, 100.0))


def test_the_plan_is_plus_w_then_quiet_then_minus_w():
    plan = at.AntitheticPlan(window_steps=3, gap_steps=2)
    assert [plan.sign(k) for k in range(-1, 10)] == [0, 1, 1, 1, 0, 0, -1, -1, -1, 0, 0]
    assert [plan.slot(k) for k in (0, 2, 3, 5, 7, 8)] == [(0, 0), (0, 2), None, (1, 0),
                                                           (1, 2), None]
    assert plan.total_steps == 8


def test_a_periods_readings_take_each_channel_where_the_sensors_read_it():
    x = np.arange(7.0)
    x_dot = np.arange(28.0).reshape(4, 7) + 100
    v = np.array([10.0, 11.0, 12.0, 13.0])
    rows_d = at.measured_derivative_rows(TYPICAL_MISSING)
    assert rows_d == (0, 2)  # theta', eta' are the gyros' q, eta_dot again: not derivatives
    y = at.sub_sample_rows(x, x_dot, v, TYPICAL_MISSING, rows_d)
    assert y.shape == (4, 9)
    np.testing.assert_array_equal(y[:, 0], v)  # V at every sub-sample
    np.testing.assert_array_equal(y[:, 4], x_dot[:, 3])  # q from the pitch gyro (theta')
    np.testing.assert_array_equal(y[:, 6], x_dot[:, 5])  # eta_dot from the panel gyro
    np.testing.assert_array_equal(y[:, 7:], x_dot[:, [0, 2]])  # V', h'
    for c in (1, 2, 3, 5):  # alpha, h, theta, eta: the Sensors sample only (the last)
        assert np.isnan(y[:3, c]).all() and y[3, c] == x[c]


def test_the_noise_estimate_finds_white_noise_under_a_smooth_signal():
    rng = np.random.default_rng(0)
    t = np.arange(40_000) * H
    signal = 0.05 * np.sin(0.7 * t) + 0.02 * np.sin(9.0 * t)
    y = np.column_stack([signal + 1e-3 * rng.standard_normal(len(t)),
                         signal + 1e-5 * rng.standard_normal(len(t))])
    slow = np.ones(len(t), bool)
    slow[3::4] = False
    y[slow, 1] = np.nan  # read at a quarter of the rate: the gaps are skipped
    std = at.noise_std(y)
    assert std[0] == pytest.approx(1e-3, rel=0.03)
    assert std[1] == pytest.approx(1e-5, rel=0.10)
    assert at.noise_std(np.column_stack([signal]))[0] > 0  # ideal sensors: finite weights


def _windows(c, noise, seed, seconds=40.0, rms=1e-3, every=N_SUB):
    """+w and -w windows of the linear model (open loop, multisine on the positions), the
    slow channels read every ``every`` sub-samples, white noise of ``noise`` x STD."""
    rng = np.random.default_rng(seed)
    n = int(seconds / H)
    t = np.arange(n) * H
    w = rng.uniform(0.3, 20.0, (2, 12))
    ph = rng.uniform(0, 2 * np.pi, (2, 12))
    u = rms * np.sin(w[None] * t[:, None, None] + ph[None]).sum(-1) / np.sqrt(6)
    out = []
    for sign in (1.0, -1.0):
        x = oe.simulate(c.A, c.B, np.zeros(7), sign * u, H)
        y = oe.outputs(c.A, c.B, x, sign * u, DERIV)
        y = y + noise * STD * rng.standard_normal(y.shape)
        for col in (1, 2, 3, 5):
            keep = np.zeros(n, bool)
            keep[every - 1::every] = True
            y[~keep, col] = np.nan
        out += [y, sign * u]
    return out


def _data(c, noise, seed, max_gap=1e-2, **kw):
    yp, up, ym, um = _windows(c, noise, seed, **kw)
    rng = np.random.default_rng(100 + seed)
    A0 = c.A * (1 + 0.05 * rng.standard_normal(c.A.shape))
    B0 = c.B * (1 + 0.05 * rng.standard_normal(c.B.shape))
    known = [i for i in range(7) if i not in at.DYNAMIC_ROWS]
    A0[known], B0[known] = c.A[known], c.B[known]
    return at.AntitheticData(yp, up, ym, um, DERIV, H, A0, B0, c.C, max_gap, seed)


def test_on_linear_data_with_slow_channels_the_gain_is_near_optimal_and_applied():
    c = load_design_model().control
    system = augment(c.A, c.B, c.C)
    K_opt, _ = lqr_pi(system, Q, R)
    K_bad = 3.0 * K_opt  # a poor gain in use: the new one must be applied
    # open loop (a multisine on the positions) carries less than the autopilot's closed
    # loop: 40 s at 1/1000 of typical here (measured: gap 9e-4, predicted 3.7e-3)
    result = at.solve_antithetic(_data(c, 0.1, 0), Q, R, K_bad)
    assert result.accepted, result.reason
    gap = relative_cost_gap(system, result.K, Q, R)
    assert gap <= 2e-3, gap
    d = result.details
    assert d["chi2_per_dof"] == pytest.approx(1.0, abs=0.05)  # the noise estimate is right
    assert d["predicted_gap"] <= 1e-2 and d["better_fraction"] >= 0.9
    assert gap <= d["predicted_gap_p90"]  # the fit's own 90th percentile covers the truth


def test_noise_the_data_cannot_carry_is_rejected_with_the_bar_in_the_reason():
    c = load_design_model().control
    K_opt, _ = lqr_pi(augment(c.A, c.B, c.C), Q, R)
    result = at.solve_antithetic(_data(c, 1.0, 1, max_gap=1e-4), Q, R, K_opt)
    assert not result.accepted
    assert result.reason_code == at.OE_NOT_SUPPORTED, result.reason
    assert "expected cost gap is" in result.reason and "bar 0.0001" in result.reason


def test_missing_periods_and_bad_shapes_are_rejected_not_raised():
    c = load_design_model().control
    K_opt, _ = lqr_pi(augment(c.A, c.B, c.C), Q, R)
    d = _data(c, 1.0, 2, seconds=5.0)
    import dataclasses
    gaps = dataclasses.replace(d, n_missing_steps=3)
    r = at.solve_antithetic(gaps, Q, R, K_opt)
    assert not r.accepted and "3 sensor periods missing" in r.reason
    short = dataclasses.replace(d, y_minus=d.y_minus[:-4])
    r = at.solve_antithetic(short, Q, R, K_opt)
    assert not r.accepted and "differ in shape" in r.reason
    inf = d.y_plus.copy()
    inf[10, 0] = math.inf
    r = at.solve_antithetic(dataclasses.replace(d, y_plus=inf), Q, R, K_opt)
    assert not r.accepted and "non-finite" in r.reason


def test_the_confidence_says_which_gain_the_draws_prefer():
    c = load_design_model().control
    system = augment(c.A, c.B, c.C)
    K_opt, _ = lqr_pi(system, Q, R)
    K_poor = 2.0 * K_opt
    p = len(at.DYNAMIC_ROWS) * 9
    cov = 1e-20 * np.eye(p)  # the model known almost exactly
    good = at.confidence_of_fit(c.A, c.B, c.C, cov, at.DYNAMIC_ROWS, K_opt, K_poor, Q, R)
    bad = at.confidence_of_fit(c.A, c.B, c.C, cov, at.DYNAMIC_ROWS, K_poor, K_opt, Q, R)
    assert good.better_fraction == 1.0 and good.gap_quantile <= 1e-9
    assert good.expected_gap <= good.gap_quantile
    assert bad.better_fraction == 0.0
    true_gap = relative_cost_gap(system, K_poor, Q, R)
    assert bad.gap_quantile == pytest.approx(true_gap, rel=1e-4)
    assert bad.expected_gap == pytest.approx(true_gap, rel=1e-4)
    assert at.confidence_of_fit(c.A, c.B, c.C, np.full((p, p), np.nan), at.DYNAMIC_ROWS,
                                K_opt, K_poor, Q, R).expected_gap == math.inf
