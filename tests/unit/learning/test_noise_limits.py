"""The estimators that studies/noise_limits.py compares on noisy data (issue 15) are exact
without noise: so what they give on noisy data is the noise's doing, not theirs."""

from __future__ import annotations

import numpy as np

from studies import noise_limits


def test_instruments_are_the_loop_itself_and_every_estimator_is_exact_without_noise():
    rec = noise_limits.record(scale=0.0, seed=1, rms=3e-4, window_s=20.8)
    assert rec is not None and len(rec["panels"]) > 1000
    inst = noise_limits.instrument_panels(rec)
    # ideal sensors on the linear plant: the design model's closed loop through the same
    # filters, driven by the recorded excitation, IS the data (to the panels' rounding)
    Z = np.vstack([p[1] for p in rec["panels"]])
    Zi = np.vstack([p[1] for p in inst])
    assert np.linalg.norm(Z - Zi) <= 1e-4 * np.linalg.norm(Z)
    for solve in (noise_limits.solve_irl, lambda r: noise_limits.solve_irl_iv(r, inst),
                  lambda r: noise_limits.solve_model_iv(r, inst)):
        ok, why, K = solve(rec)
        assert ok, why
        assert noise_limits._gap(rec, K) < 1e-5


def test_the_model_must_be_known_to_a_fraction_of_a_percent():
    one, every = noise_limits.sensitivity(rel=0.01, draws=5)
    assert 1e-3 <= one[0][0] <= 1e-2  # one entry 1 % off already costs the 1e-3 bar
    assert one[0][0] >= max(g for g, _ in one[1:])
    assert len(every) == 5 and min(every) > 0.0


def test_the_odd_part_of_mirrored_windows_on_the_linear_plant_is_the_window_itself():
    # (d(+w) - d(-w)) / 2 keeps the linear response whole: on the linear plant without noise
    # it IS the +w window (both flown from the same steady flight), so what it removes on
    # the nonlinear plant is the even-order response only
    plus = noise_limits.record(scale=0.0, seed=2, rms=3e-4, window_s=20.8)
    minus = noise_limits.record(scale=0.0, seed=2, rms=3e-4, window_s=20.8, sign=-1.0,
                                excitation=plus["excitation"])
    odd = noise_limits.odd_part(plus, minus)
    Z = np.vstack([p[1] for p in plus["panels"]])
    Zo = np.vstack([p[1] for p in odd["panels"]])
    Zm = np.vstack([p[1] for p in minus["panels"]])
    assert np.linalg.norm(Zm + Z) <= 1e-9 * np.linalg.norm(Z)  # mirrored
    assert np.linalg.norm(Zo - Z) <= 1e-9 * np.linalg.norm(Z)
    np.testing.assert_allclose([p[4] for p in odd["panels"]], [p[4] for p in plus["panels"]])
