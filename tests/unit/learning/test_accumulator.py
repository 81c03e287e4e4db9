"""The online accumulator: one sample at a time, O(interval) memory, same rows as the batch."""

import numpy as np
import pytest

from autopilot.learning.accumulator import IntervalAccumulator, accumulate


def _signals(n_samples=401, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n_samples) * 1e-3
    w = rng.uniform(1, 30, size=(3, 4))
    Z = np.stack([np.sin(w[i, 0] * t) + 0.3 * np.cos(w[i, 1] * t) for i in range(3)], axis=1)
    V = np.stack([np.cos(w[i, 2] * t) for i in range(2)], axis=1)
    return t, Z, V


def test_online_rows_equal_the_vectorized_batch():
    t, Z, V = _signals()
    acc = IntervalAccumulator(3, 2, samples_per_interval=20, sample_step_s=1e-3)
    closed = [acc.add(ti, z, v) for ti, z, v in zip(t, Z, V, strict=True)]
    assert sum(closed) == 20
    online, batch = acc.data(), accumulate(Z, V, 20, 1e-3)
    for name in ("delta_zz", "I_zz_distinct", "I_zv"):
        np.testing.assert_allclose(getattr(online, name), getattr(batch, name), rtol=0,
                                   atol=1e-15)


def test_rows_are_the_interval_integrals_of_known_signals():
    # z = [t, 1], v = [2]: int t^2 = T^3/3, int t = T^2/2, int 1 = T; exact under Boole.
    k, h = 8, 0.01
    t = np.arange(k + 1) * h
    Z = np.stack([t, np.ones_like(t)], axis=1)
    V = np.full((k + 1, 1), 2.0)
    d = accumulate(Z, V, k, h)
    T = k * h
    np.testing.assert_allclose(d.I_zz_distinct[0], [T**3 / 3, T**2 / 2, T], rtol=1e-12)
    np.testing.assert_allclose(d.I_zv[0], [2 * T**2 / 2, 2 * T], rtol=1e-12)
    np.testing.assert_allclose(d.delta_zz[0], [T**2, T, 0.0], atol=1e-15)
    np.testing.assert_allclose(d.I_zz[0], [T**3 / 3, T**2 / 2, T**2 / 2, T], rtol=1e-12)


def test_memory_holds_one_interval_of_samples():
    acc = IntervalAccumulator(7, 2, samples_per_interval=20, sample_step_s=1e-3)
    assert acc._Z.shape == (21, 7) and acc._V.shape == (21, 2)


def test_nan_sample_drops_the_interval_and_never_enters_the_data():
    t, Z, V = _signals()
    acc = IntervalAccumulator(3, 2, samples_per_interval=20, sample_step_s=1e-3)
    for i, (ti, z, v) in enumerate(zip(t, Z, V, strict=True)):
        if i == 50:
            z = z.copy()
            z[1] = np.nan
        acc.add(ti, z, v)
    d = acc.data()
    assert acc.n_rejected_samples == 1 and d.n_dropped == 1
    # 2 whole intervals before the NaN; collection restarts at the next sample: 17 after it
    assert np.all(np.isfinite(d.I_zz_distinct)) and d.n_intervals == 19


def test_timing_gap_drops_the_interval_in_progress():
    t, Z, V = _signals()
    acc = IntervalAccumulator(3, 2, samples_per_interval=20, sample_step_s=1e-3)
    for i, (ti, z, v) in enumerate(zip(t, Z, V, strict=True)):
        if i != 30:  # a lost sample
            acc.add(ti, z, v)
    assert acc.data().n_dropped == 1


def test_samples_before_the_start_time_are_ignored_and_collection_stops_when_full():
    t, Z, V = _signals()
    acc = IntervalAccumulator(3, 2, 20, 1e-3, start_time_s=0.1, max_intervals=5)
    for ti, z, v in zip(t, Z, V, strict=True):
        acc.add(ti, z, v)
    assert acc.full and acc.n_intervals == 5
    expected = accumulate(Z[100:], V[100:], 20, 1e-3).rows(0, 5)
    np.testing.assert_allclose(acc.data().I_zv, expected.I_zv, atol=1e-15)


def test_non_positive_sample_step_is_refused():
    with pytest.raises(ValueError):
        IntervalAccumulator(3, 2, 20, 0.0)
