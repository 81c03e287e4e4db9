"""studies/noise_crb.py: the Cramer-Rao bound of a noisy learning window (issue 15), tested
against closed-form sensitivities and its scaling laws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant_sim.boundary import STATE_TO_SI
from plant_sim.sensors import TYPICAL
from studies import noise_crb


def test_the_typical_sets_independent_readings_in_model_units():
    slots, std = noise_crb.measured_channels(TYPICAL)
    # the seven states, the accelerometer (V') and the vertical speed (h'); theta' and
    # eta' are the q and eta_dot gyros again: no new information
    assert slots == [0, 1, 2, 3, 4, 5, 6, 7, 9]
    assert std[0] == pytest.approx(0.1 / STATE_TO_SI[0]) and std[1] == 2e-3
    assert std[7] == pytest.approx(0.02 / STATE_TO_SI[0])
    assert std[8] == pytest.approx(0.1 / STATE_TO_SI[2])


def test_fisher_information_of_a_first_order_plant_matches_closed_form_sensitivities():
    # x' = a x + b u (+ d), u = 1 from x(0) = 0: x = b (e^{at} - 1) / a, and
    #   dx/db = dx/dd = (e^{at} - 1) / a, dx/dx0 = e^{at},
    #   dx/da = b (t e^{at} / a - (e^{at} - 1) / a^2); x and x' measured.
    a, b, h, N = -0.7, 2.0, 1e-3, 4000
    t = np.arange(N) * h
    e = np.exp(a * t)
    x = b * (e - 1) / a
    xu = np.column_stack([x, np.ones(N)])
    sx, sxd = 0.1, 0.3
    F = noise_crb.fisher_information(np.array([[a]]), xu, h, [0, 7], np.array([sx, sxd]),
                                     rows=(0,), chunk=700)
    # parameters: theta = (a, b), x0, d, offset
    s_a = b * (t * e / a - (e - 1) / a**2)
    s_b = (e - 1) / a
    s_x0 = e
    sens = {0: s_a, 1: s_b, 2: s_x0, 3: s_b, 4: np.ones(N)}
    xdot = {0: a * s_a + x, 1: a * s_b + 1, 2: a * s_x0, 3: a * s_b + 1, 4: np.zeros(N)}
    for i in range(5):
        for j in range(5):
            want = np.sum(sens[i] * sens[j]) / sx**2 + np.sum(xdot[i] * xdot[j]) / sxd**2
            # the ZOH on x in dx/da's forcing is first order in h; the others are exact
            tol = 2e-3 if 0 in (i, j) else 1e-9
            assert F[i, j] == pytest.approx(want, rel=tol, abs=1e-12 * abs(F).max()), (i, j)


def test_the_bound_scales_with_the_noise_variance():
    rng = np.random.default_rng(3)
    A = np.array([[-0.5, 1.0], [-2.0, -0.3]])
    xu = rng.standard_normal((3000, 3))
    slots, std = [0, 1], np.array([0.2, 0.05])
    c1 = noise_crb.theta_covariance(
        noise_crb.fisher_information(A, xu, 1e-2, slots, std, rows=(1,)), 3)
    c3 = noise_crb.theta_covariance(
        noise_crb.fisher_information(A, xu, 1e-2, slots, 3 * std, rows=(1,)), 3)
    np.testing.assert_allclose(c3, 9 * c1, rtol=1e-8)
    assert np.all(np.linalg.eigvalsh(c1) > 0)


def test_a_longer_window_bounds_the_gap_lower_and_the_excursions_are_the_loops():
    short = noise_crb.bound(0.01, 1e-3, 10.0, draws=10)
    longer = noise_crb.bound(0.01, 1e-3, 30.0, draws=10)
    assert longer["median"] < short["median"]
    assert 0 < short["deta_deg"] < 0.5 and 0 < short["dv_m_s"] < 0.5
    assert all(math.isfinite(v) for v in (short["dv_m_s"], longer["deta_deg"]))


@pytest.mark.parametrize("argv", [["--scale", "0"], ["--rms", "1"], ["--window", "0.5"],
                                  ["--draws", "5"], ["--scale", "nan"]])
def test_the_cli_refuses_bad_input_with_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        noise_crb.main(argv)
    assert exc.value.code == 2 and "error" in capsys.readouterr().err


def test_the_antithetic_bound_is_below_the_single_windows():
    one = noise_crb.bound(0.01, 1e-3, 20.0, draws=10)
    pair = noise_crb.bound(0.01, 1e-3, 20.0, draws=10, antithetic=True)
    assert pair["median"] < one["median"]
