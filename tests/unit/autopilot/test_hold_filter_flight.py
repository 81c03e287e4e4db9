"""The hold's Kalman filter (``HOLD_EST 1``) flying the nonlinear plant on ``typical``
sensors: the autopilot's core and the plant's core in one loop, seeded."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from bench import noise_ladder, offline

SECONDS = 150.0


def _dihedral_from_trim_deg(hold_est: int, seed: int) -> tuple[np.ndarray, object]:
    core, plant, _s, _m, x_trim = noise_ladder.steady_vehicle(1.0, seed, 1,
                                                              {"HOLD_EST": hold_est})
    de = np.empty(int(SECONDS * 100))
    for k in range(len(de)):
        offline.step(core, plant)
        de[k] = math.degrees(plant.sim.x[5] - x_trim[5])
    return de, core


def test_the_filter_stops_the_dihedral_wander_of_the_hold():
    """With no excitation, the factory gain's dihedral from trim over 150 s (after the
    steady wait): measured on seed 2, 1.11 deg at most (0.62 rms) on the measured
    derivatives, 0.41 (0.20 rms) through the filter; on seed 4, 0.88 (0.55) and 0.34 (0.19)."""
    raw, _ = _dihedral_from_trim_deg(0, 2)
    filtered, core = _dihedral_from_trim_deg(1, 2)
    assert core._hold_est is not None and core._hold_est.running
    rms = lambda d: float(np.sqrt(np.mean(d * d)))  # noqa: E731
    assert rms(filtered) < 0.5 * rms(raw), (rms(filtered), rms(raw))
    assert np.abs(filtered).max() < 0.5
    # said once, with the noise it estimated from the readings (typical: V 0.1 m/s, ...)
    assert len(core.events) == 1 and core.events[0].startswith("hold filter in charge: "
                                                               "sensor noise V 0.")
    assert "h' 0.1" in core.events[0] or "h' 0.09" in core.events[0], core.events


def test_a_filter_it_cannot_design_is_said_and_the_hold_goes_on():
    core, plant, _s, _m, x_trim = noise_ladder.steady_vehicle(0.01, 1, 1, {"HOLD_EST": 0})
    A, B, C = core.s.oe_model
    bad = np.array(A, float)
    bad[0, 0] = math.nan
    core.s = dataclasses.replace(core.s, hold_estimator=True, oe_model=(bad, B, C))
    for _ in range(1500):
        offline.step(core, plant)
    assert [e for e in core.events if e.startswith("hold filter not used")] != []
    assert len([e for e in core.events if e.startswith("hold filter")]) == 1  # said once
    assert abs(plant.sim.x[0] - x_trim[0]) < 0.05  # ft/s: still holding the speed
    assert np.all(np.isfinite(core._u))


def test_the_linear_loop_shows_the_same_and_the_bench_refuses_bad_arguments(capsys):
    """``bench.hold_wander``'s linear closed loop (design model, factory gain), seed 2,
    150 s: measured 0.54 deg rms on the measured derivatives, 0.17 through the filter."""
    from bench import hold_wander

    std = hold_wander.typical_std_imperial()
    np.testing.assert_allclose(std[[0, 2, 7, 8]], [0.328, 1.640, 0.0656, 0.328], rtol=1e-3)
    raw = hold_wander._rms(hold_wander.linear_wander(std, False, 170.0, 2))
    filtered = hold_wander._rms(hold_wander.linear_wander(std, True, 170.0, 2))
    assert filtered < 0.5 * raw, (filtered, raw)
    for bad in (["--seconds", "5"], ["--seconds", "nan"], ["--seeds", "0"]):
        with pytest.raises(SystemExit) as exc:
            hold_wander.main(bad)
        assert exc.value.code == 2 and "error" in capsys.readouterr().err
