"""Output error on antithetic windows (autopilot/learning/output_error.py): known answers on
the linear design model, the noise's chi-square, the odd part, bad data."""

from __future__ import annotations

import numpy as np
import pytest

from autopilot.baseline import load_design_model
from autopilot.learning import output_error as oe

ROWS = (0, 1, 4, 6)
DERIV = (0, 2)
H = 0.0025
STD = np.array([3e-3, 2e-5, 1.6e-2, 2e-5, 2e-5, 2e-5, 2e-5, 7e-4, 3e-3])  # 1/100 typical, ft


def _inputs(n_steps: int, seed: int) -> np.ndarray:
    """Piecewise linear inputs (a random multisine sampled every H, rad)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_steps) * H
    w = rng.uniform(0.3, 30.0, (2, 12))
    ph = rng.uniform(0, 2 * np.pi, (2, 12))
    return 1e-3 * np.sin(w[None] * t[:, None, None] + ph[None]).sum(-1) / np.sqrt(6)


def _data(A, B, u, x0, noise_std=None, seed=0):
    x = oe.simulate(A, B, x0, u, H)
    y = oe.outputs(A, B, x, u, DERIV)
    if noise_std is not None:
        y = y + noise_std * np.random.default_rng(seed).standard_normal(y.shape)
    return y


def _start(c, rel, seed):
    rng = np.random.default_rng(seed)
    A0 = c.A * (1 + rel * rng.standard_normal(c.A.shape))
    B0 = c.B * (1 + rel * rng.standard_normal(c.B.shape))
    known = [i for i in range(7) if i not in ROWS]
    A0[known], B0[known] = c.A[known], c.B[known]
    return A0, B0


def test_foh_simulation_is_exact_for_piecewise_linear_inputs():
    c = load_design_model().control
    u = _inputs(400, 1)
    x = oe.simulate(c.A, c.B, np.zeros(7), u, H)
    # the same system refined 8 times, u interpolated linearly: the same samples
    fine_u = np.vstack([u[k] + (u[k + 1] - u[k]) * j / 8 for k in range(len(u) - 1)
                        for j in range(8)] + [u[-1]])
    xf = oe.simulate(c.A, c.B, np.zeros(7), fine_u, H / 8)[::8]
    np.testing.assert_allclose(x, xf, rtol=0, atol=1e-12 * np.abs(x).max() + 1e-18)


def test_noise_free_data_give_the_model_back_from_a_start_5_percent_off():
    c = load_design_model().control
    u = _inputs(6000, 2)
    x0 = np.array([0.01, 1e-4, 0.5, 2e-4, -1e-4, 3e-4, 0.0])
    y = _data(c.A, c.B, u, x0)
    A0, B0 = _start(c, 0.05, 3)
    fit = oe.fit_output_error(y, u, A0, B0, rows=ROWS, derivative_rows=DERIV, std=STD, h=H)
    assert fit.ok, fit.reason
    M, M0 = np.hstack([fit.A, fit.B]), np.hstack([c.A, c.B])
    assert np.max(np.abs(M - M0)) <= 1e-6 * np.max(np.abs(M0))
    np.testing.assert_allclose(fit.x0, x0, rtol=1e-5, atol=1e-9)
    assert fit.cost <= 1e-8 * fit.cost_start


def test_on_noisy_data_the_cost_is_the_noises_chi_square_and_the_covariance_its_scatter():
    c = load_design_model().control
    u = _inputs(4000, 4)
    z2, costs = [], []
    for seed in range(4):
        y = _data(c.A, c.B, u, np.zeros(7), STD, seed)
        fit = oe.fit_output_error(y, u, c.A, c.B, rows=ROWS, derivative_rows=DERIV,
                                  std=STD, h=H)
        assert fit.ok, fit.reason
        costs.append(fit.cost)
        err = (np.hstack([fit.A, fit.B]) - np.hstack([c.A, c.B]))[list(ROWS)].ravel()
        w, V = np.linalg.eigh(fit.covariance)  # the error whitened by the fit's covariance
        z2.append(np.mean(((V.T @ err) / np.sqrt(w)) ** 2))
    dof = y.size - (len(ROWS) * 9 + 7)
    assert np.mean(costs) == pytest.approx(dof, rel=0.02)  # ~ chi^2 with dof degrees
    # a standard normal in each of the 36 directions: mean square 1 (measured 1.08-1.56:
    # the iteration stops where a step gains less than 1e-7 of the cost)
    assert 0.7 <= np.mean(z2) <= 1.8, z2


def test_the_odd_part_keeps_the_linear_response_and_cancels_the_even_one():
    rng = np.random.default_rng(5)
    lin, quad = rng.standard_normal((50, 9)), rng.standard_normal((50, 9))
    ul = rng.standard_normal((50, 2))
    a = 0.3
    y, u = oe.odd_part(a * lin + a**2 * quad, a * ul, -a * lin + a**2 * quad, -a * ul)
    np.testing.assert_allclose(y, a * lin, atol=1e-15)
    np.testing.assert_allclose(u, a * ul, atol=1e-15)
    with pytest.raises(ValueError, match="differ in shape"):
        oe.odd_part(lin, ul, lin[:-1], ul)


@pytest.mark.parametrize(("bad", "why"), [("inf", "non-finite"), ("short", "too short"),
                                          ("shape", "wrong shape"), ("unread", "non-finite")])
def test_bad_data_are_refused_with_a_reason_never_raised(bad, why):
    c = load_design_model().control
    u = _inputs(3000, 6)
    y = _data(c.A, c.B, u, np.zeros(7))
    if bad == "inf":
        y[100, 3] = np.inf
    elif bad == "unread":  # a channel never read (NaN everywhere) determines nothing
        y[:, 3] = np.nan
    elif bad == "short":
        y, u = y[:50], u[:50]
    else:
        y = y[:, :8]
    fit = oe.fit_output_error(y, u, c.A, c.B, rows=ROWS, derivative_rows=DERIV, std=STD, h=H)
    assert not fit.ok and why in fit.reason
    np.testing.assert_array_equal(fit.A, c.A)  # the start model, untouched


def test_a_nan_reading_is_one_not_taken_and_the_fit_goes_on_without_it():
    # channels read at a quarter of the rate (the services' Sensors samples between bursts)
    c = load_design_model().control
    u = _inputs(6000, 2)
    x0 = np.array([0.01, 1e-4, 0.5, 2e-4, -1e-4, 3e-4, 0.0])
    y = _data(c.A, c.B, u, x0)
    for col in (1, 2, 3, 5):
        y[np.arange(len(y)) % 4 != 3, col] = np.nan
    A0, B0 = _start(c, 0.05, 3)
    fit = oe.fit_output_error(y, u, A0, B0, rows=ROWS, derivative_rows=DERIV, std=STD, h=H)
    assert fit.ok, fit.reason
    M, M0 = np.hstack([fit.A, fit.B]), np.hstack([c.A, c.B])
    assert np.max(np.abs(M - M0)) <= 1e-6 * np.max(np.abs(M0))
