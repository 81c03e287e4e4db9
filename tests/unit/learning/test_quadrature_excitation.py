"""Quadrature weights and exploration signals."""

import numpy as np
import pytest

from autopilot.learning.excitation import paper_eq38, sum_of_sines
from autopilot.learning.quadrature import interval_weights


@pytest.mark.parametrize("rule,k,degree", [("trapezoid", 3, 1), ("simpson", 4, 3),
                                           ("boole", 8, 5)])
def test_rules_integrate_polynomials_of_their_degree_exactly(rule, k, degree):
    h = 0.01
    t = np.arange(k + 1) * h
    w = interval_weights(rule, k, h)
    for d in range(degree + 1):
        exact = (k * h) ** (d + 1) / (d + 1)
        assert w @ t**d == pytest.approx(exact, rel=1e-12)


def test_boole_error_is_orders_below_simpson_and_trapezoid_on_a_sine():
    k, h = 20, 0.001
    t = np.arange(k + 1) * h
    f = np.sin(50 * t)
    exact = (1 - np.cos(50 * k * h)) / 50
    errs = {r: abs(interval_weights(r, k, h) @ f - exact) for r in ("trapezoid", "simpson",
                                                                     "boole")}
    assert errs["boole"] < 1e-3 * errs["simpson"] < 1e-3 * errs["trapezoid"]


def test_boole_rejects_a_step_count_that_is_not_a_multiple_of_four():
    with pytest.raises(ValueError, match="multiple of 4"):
        interval_weights("boole", 10, 0.001)


def test_unknown_rule_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown quadrature"):
        interval_weights("gauss", 4, 0.1)


def test_multisine_is_seeded_independent_per_channel_and_hits_its_rms():
    a = sum_of_sines(2, rms=3e-5, seed=7)
    b = sum_of_sines(2, rms=3e-5, seed=7)
    np.testing.assert_array_equal(a.frequencies_rad_s, b.frequencies_rad_s)
    assert not np.any(np.isin(a.frequencies_rad_s[0], a.frequencies_rad_s[1]))
    t = np.arange(0, 200, 1e-3)
    # close frequency pairs beat slowly, so a finite record matches the rms to ~10 %
    np.testing.assert_allclose(np.sqrt(np.mean(a(t) ** 2, axis=0)), 3e-5, rtol=0.15)
    np.testing.assert_allclose(a.rms, 3e-5, rtol=1e-12)
    assert a(0.5).shape == (2,) and a(t[:10]).shape == (10, 2)


def test_multisine_frequencies_stay_in_the_band():
    a = sum_of_sines(2, band_rad_s=(0.2, 50.0), seed=1)
    assert a.frequencies_rad_s.min() >= 0.2 and a.max_frequency_rad_s <= 50.0


def test_identical_channels_option_repeats_channel_zero():
    a = sum_of_sines(2, seed=3, identical_channels=True)
    np.testing.assert_array_equal(a(np.arange(5.0))[:, 0], a(np.arange(5.0))[:, 1])


def test_paper_eq38_has_amplitude_1000_and_200_sines_in_plus_minus_200_rad_s():
    e = paper_eq38(2, seed=0)
    assert e.amplitudes.shape == (2, 200) and np.all(e.amplitudes == 1000.0)
    assert e.max_frequency_rad_s <= 200.0
    assert e(0.0) == pytest.approx(np.zeros(2))  # zero phases: e(0) = 0
