"""The hold's Kalman filter (``HOLD_EST 1``) flying the nonlinear plant on ``typical``
sensors: the autopilot's core and the plant's core in one loop, seeded."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from autopilot.baseline import factory_gain, load_design_model
from hfa_harness import offline
from studies import noise_ladder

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
    assert core.z.hold_estimator is not None and core.z.hold_estimator.running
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
    """``studies.hold_wander``'s linear closed loop (design model, factory gain), 150 s,
    seeds 0-2: measured 0.69, 0.89, 0.36 deg rms on the measured derivatives, 0.18, 0.20,
    0.21 through the filter (pooled 0.68 and 0.20). One seed is one realization of a slow
    random process (seed 5: 0.235 and 0.238), so the seeds are pooled."""
    from studies import hold_wander

    std = hold_wander.typical_std_imperial()
    np.testing.assert_allclose(std[[0, 2, 7, 8]], [0.328, 1.640, 0.0656, 0.328], rtol=1e-3)
    raw, filtered = (hold_wander._rms(np.concatenate(
        [hold_wander.linear_wander(std, f, 170.0, seed) for seed in range(3)]))
        for f in (False, True))
    assert filtered < 0.5 * raw, (filtered, raw)
    for bad in (["--seconds", "5"], ["--seconds", "nan"], ["--seeds", "0"]):
        with pytest.raises(SystemExit) as exc:
            hold_wander.main(bad)
        assert exc.value.code == 2 and "error" in capsys.readouterr().err


def test_the_wander_sits_at_the_closed_loops_slow_pair():
    """``studies.hold_wander --transfer``: the factory gain's closed loop on the design model
    has a slow pair (-0.027 +- 0.021j rad/s); near it an error in the law's altitude moves
    the dihedral a thousand times more than at rest (4.6 deg per ft at 0.03 rad/s, 0.004 at
    0: docs/learning/noisy-sensors.md's figure for a constant offset). The frequency response is
    checked against the loop flown in time (exact discretization, 0.1 s steps): a constant
    altitude error, and a sine at 0.03 rad/s after its transient."""
    from scipy.linalg import expm

    from studies import hold_wander

    model = load_design_model()
    K = factory_gain(model)
    Acl = hold_wander.closed_loop(model, K)
    poles = np.linalg.eigvals(Acl)
    slow = min(poles, key=lambda p: abs(p))
    assert -0.05 < slow.real < 0 and abs(slow.imag) > 0.01 and np.all(poles.real < 0), poles
    at_rest = hold_wander.dihedral_per_estimate_error(model, K, 0.0)
    near_slow = hold_wander.dihedral_per_estimate_error(model, K, 0.03)
    assert at_rest[2] == pytest.approx(0.004, rel=0.1) and near_slow[2] > 1000 * at_rest[2]

    h = 0.1
    M = np.zeros((9, 9))
    M[:8, :8], M[:7, 8] = Acl, -model.B @ K[:, 2]  # the altitude error, held over a step
    E = expm(M * h)
    Ed, Ge = E[:8, :8], E[:8, 8]

    def fly(error, seconds):
        s, out = np.zeros(8), []
        for k in range(int(seconds / h)):
            s = Ed @ s + Ge * error(k * h)
            out.append(math.degrees(s[5]))
        return np.array(out)

    assert fly(lambda t: 1.0, 800.0)[-1] == pytest.approx(at_rest[2], rel=0.02)
    w = 0.03
    sine = fly(lambda t: math.sin(w * t), 2000.0)[int(1000.0 / h):]  # 1000 s: settled
    assert np.abs(sine).max() == pytest.approx(near_slow[2], rel=0.02)
