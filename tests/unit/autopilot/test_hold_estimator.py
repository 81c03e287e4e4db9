"""The hold's Kalman filter (``autopilot/hold_estimator.py``): known answers on the design
model, seeded noise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot import hold_estimator as he
from autopilot.baseline import load_design_model
from studies import hold_wander as hw
from studies.hold_wander import H_S, MISSING, typical_std_imperial

TRIM = np.array([68.0, 0.0489, 40000.0, 0.0489, 0.0, 0.0873, 0.0])
TYPICAL_STD = typical_std_imperial()
"""``typical`` in imperial units: the 7 states, then V' and h' (``plant_sim/sensors.py``)."""


@pytest.fixture(scope="module")
def model():
    return load_design_model()


def readings(rng, x, x_dot, std=TYPICAL_STD):
    return hw.readings(rng, x, x_dot, std)


def fly_linear(model, seconds: float, seed: int = 3):
    """The design model flown open loop on a small multisine, read by ``typical`` sensors
    through the filter: ``(estimator, [(x_hat - x, z, x')])`` once the filter runs."""
    rng = np.random.default_rng(seed)
    w = np.array([0.3, 0.7, 1.3, 2.9, 5.1])
    phase = rng.uniform(0.0, 2 * math.pi, (2, 5))

    def multisine(st):
        return 1e-3 * np.sin(w * st.k * H_S + phase).sum(axis=1) / math.sqrt(2.5)

    out, est = [], None
    for st in hw.linear_flight(model, TYPICAL_STD, seconds, seed, multisine, TRIM):
        est = st.est
        if st.w is not None:
            out.append((est._xi[:7] - st.x, st.w, st.x_dot))
    return est, out


def test_the_noise_is_estimated_from_the_readings_within_10_percent(model):
    est, _ = fly_linear(model, 12.0)
    assert est.design is not None and est.design.derivative_channels == (0, 2)
    np.testing.assert_allclose(est.design.noise_std, TYPICAL_STD, rtol=0.1)


def test_on_the_design_model_the_estimate_beats_every_sensor(model):
    """Seeded, 120 s after the filter took over: the error of each state's estimate over
    the sensor's own noise: measured 0.05 V, 0.07 alpha, 0.02 h, 0.09 theta, 0.54 q,
    0.10 eta, 0.38 eta_dot."""
    _, out = fly_linear(model, 130.0)
    err = np.array([e for e, _, _ in out])
    ratio = np.sqrt((err ** 2).mean(axis=0)) / TYPICAL_STD[:7]
    assert np.all(ratio[[0, 1, 2, 3, 5]] < 0.15), ratio
    assert np.all(ratio[[4, 6]] < 0.7), ratio
    # the law's z is the estimate's step: its sum is the estimate's change (no walk)
    z = np.array([z for _, z, _ in out])
    assert np.abs(z[:, 0]).max() * H_S < 0.05  # V moves < 0.05 ft/s a step


def test_unbiased_in_steady_flight_away_from_the_design_trim(model):
    """A steady state the design model does not trim at (V 75 ft/s, 35,000 ft, 11 deg
    dihedral, another alpha): at rest the filter's z goes to 0 and its estimate to the
    state, exactly (the model lives in derivative space: at rest x' = 0, v = 0)."""
    x = np.array([75.0, 0.061, 35000.0, 0.061, 0.0, 0.19, 0.0])
    rng = np.random.default_rng(5)
    est = he.HoldEstimator(model.A, model.B)
    for _ in range(he.NOISE_SAMPLES):  # noisy readings design it
        est.update(*readings(rng, x, np.zeros(7)), np.zeros(2), MISSING, H_S)
    assert est.running
    exact = (x, np.where(np.arange(7) == 3, x[4], np.where(np.arange(7) == 5, x[6], 0.0)))
    for _ in range(30000):  # then exact ones: 300 s, the slowest mode is about 10 s
        z = est.update(*exact, np.zeros(2), MISSING, H_S)
    assert np.abs(z).max() < 1e-9
    np.testing.assert_allclose(est._xi[:7], x, rtol=0, atol=1e-8)
    assert est.airspeed_ft_s == pytest.approx(75.0, abs=1e-8)


def test_reset_starts_over_from_the_next_readings(model):
    rng = np.random.default_rng(7)
    est = he.HoldEstimator(model.A, model.B)
    got = [est.update(*readings(rng, TRIM, np.zeros(7)), np.zeros(2), MISSING, H_S)
           for _ in range(he.NOISE_SAMPLES + 1)]
    # a mean of the first readings starts it; it converges with the Kalman gain (giving
    # nothing) until the noise is known; then it gives the law's z
    assert all(g is None for g in got[:-1]) and got[-1] is not None and est.running
    est.reset()
    assert not est.running and est.design is None
    got = [est.update(*readings(rng, TRIM, np.zeros(7)), np.zeros(2), MISSING, H_S)
           for _ in range(he.NOISE_SAMPLES + 1)]
    assert all(g is None for g in got[:-1]) and got[-1] is not None


def test_a_bad_sample_is_skipped_and_the_state_kept(model):
    rng = np.random.default_rng(8)
    est = he.HoldEstimator(model.A, model.B)
    for _ in range(he.NOISE_SAMPLES + 5):
        est.update(*readings(rng, TRIM, np.zeros(7)), np.zeros(2), MISSING, H_S)
    xi = est._xi.copy()
    y, yd = readings(rng, TRIM, np.zeros(7))
    y[5] = math.nan
    assert est.update(y, yd, np.zeros(2), MISSING, H_S) is None
    assert est.update(*readings(rng, TRIM, np.zeros(7)), np.array([math.inf, 0.0]),
                      MISSING, H_S) is None
    np.testing.assert_array_equal(est._xi, xi)


def test_another_sensor_set_is_designed_for_anew(model):
    rng = np.random.default_rng(9)
    est = he.HoldEstimator(model.A, model.B, n_noise=100)
    for _ in range(100):
        est.update(*readings(rng, TRIM, np.zeros(7)), np.zeros(2), MISSING, H_S)
    assert est.design.derivative_channels == (0, 2)
    y, yd = readings(rng, TRIM, np.zeros(7))
    assert est.update(y, np.where(np.isnan(yd), 0.0, yd), np.zeros(2), 0, H_S) is None
    assert est.design is None  # every derivative measured now: collecting again


def test_a_model_it_cannot_filter_with_is_refused_with_a_reason(model):
    A = model.A.copy()
    A[0, 0] = math.nan
    with pytest.raises(ValueError):
        he.design(A, model.B, TYPICAL_STD, (0, 2), H_S)
    with pytest.raises(ValueError, match="7-state"):
        he.design(model.A[:6, :6], model.B[:6], TYPICAL_STD, (0, 2), H_S)
    est = he.HoldEstimator(A, model.B)
    rng = np.random.default_rng(10)
    got = [est.update(*readings(rng, TRIM, np.zeros(7)), np.zeros(2), MISSING, H_S)
           for _ in range(he.INIT_MEAN_SAMPLES + 5)]
    assert all(g is None for g in got) and est.failure


def test_the_noise_it_was_designed_for_is_said_in_si(model):
    est = he.HoldEstimator(model.A, model.B)
    assert est.noise_summary() == "not designed"
    est.design = he.design(model.A, model.B, TYPICAL_STD, (0, 2), H_S)
    assert est.noise_summary() == ("sensor noise V 0.1 m/s, h 0.5 m, theta 2 mrad, "
                                   "q 2 mrad/s, V' 0.02 m/s^2, h' 0.1 m/s")
    every = np.concatenate([TYPICAL_STD[:7], [0.0656, 1e-3, 0.328, 2e-3, 3e-3]])
    est.design = he.design(model.A, model.B, every, (0, 1, 2, 4, 6), H_S)
    assert est.noise_summary().endswith("alpha' 1 mrad/s, h' 0.1 m/s, q' 2 mrad/s^2, "
                                        "eta_dot' 3 mrad/s^2")
