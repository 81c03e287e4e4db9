"""The velocity-form controller: bumpless start, limits, anti-windup, guards, references."""

import numpy as np
import pytest

from autopilot.controller import VelocityFormController

K = np.array([[0.5, 0.0, -2.0], [0.0, 1.0, 0.1]])  # z = [f1, f2, e]
LOWER, UPPER = np.array([-0.2, -1.0]), np.array([0.2, 1.0])


def _ctrl(**kw):
    c = VelocityFormController(K, LOWER, UPPER, **kw)
    c.start([0.05, -0.1])
    return c


def test_start_is_bumpless_from_the_actuator_position():
    c = _ctrl()
    out = c.update(0.0, [0.0, 0.0], 0.0, 0.01)  # z = 0: nothing moves
    np.testing.assert_array_equal(out.command, [0.05, -0.1])
    assert not out.held


def test_command_integrates_minus_k_z():
    c = _ctrl()
    c.set_reference([0.0])
    z = np.array([0.1, -0.2, 0.3])
    out = c.update(0.0, z[:2], z[2], 0.01)
    np.testing.assert_allclose(out.command, np.array([0.05, -0.1]) - 0.01 * K @ z)
    np.testing.assert_allclose(out.rate, -K @ z)


def test_reference_change_enters_only_through_the_error():
    c = _ctrl()
    c.set_reference([68.0])
    out = c.update(0.0, [0.0, 0.0], 68.0, 0.01)  # on reference: no change
    np.testing.assert_array_equal(out.command, [0.05, -0.1])
    c.set_reference([70.0])  # step: e = -2, v = -K_I e, a ramp and no jump
    out = c.update(0.01, [0.0, 0.0], 68.0, 0.01)
    np.testing.assert_allclose(out.rate, -K[:, 2] * -2.0)
    np.testing.assert_allclose(out.command, [0.05 - 0.04, -0.1 + 0.002])


def test_clamping_at_the_limit_stops_windup_and_recovery_is_immediate():
    c = _ctrl()
    for k in range(200):  # a persistent error drives channel 0 into its upper limit
        out = c.update(k * 0.01, [0.0, 0.0], 1.0, 0.01)
    assert out.command[0] == pytest.approx(0.2) and out.saturated[0]
    out = c.update(2.0, [0.0, 0.0], -1.0, 0.01)  # error reverses: leaves the limit at once
    assert out.command[0] < 0.2 and not out.saturated[0]


def test_rate_limit_clips_the_rate():
    c = _ctrl(rate_limit=[0.1, 0.1])
    out = c.update(0.0, [10.0, 0.0], 0.0, 0.01)
    assert abs(out.rate[0]) == pytest.approx(0.1)


@pytest.mark.parametrize("features,output,dt", [([np.nan, 0.0], 0.0, 0.01),
                                                ([0.0, 0.0], np.inf, 0.01),
                                                ([0.0, 0.0], 0.0, np.nan),
                                                ([0.0, 0.0], 0.0, -0.01),
                                                ([0.0], 0.0, 0.01)])
def test_bad_inputs_hold_the_last_good_command(features, output, dt):
    c = _ctrl()
    good = c.update(0.0, [0.1, 0.1], 0.0, 0.01).command
    out = c.update(0.01, features, output, dt)
    assert out.held and c.n_held == 1
    np.testing.assert_array_equal(out.command, good)


def test_non_finite_excitation_holds_too():
    c = _ctrl()
    out = c.update(0.0, [0.0, 0.0], 0.0, 0.01, excitation=[np.nan, 0.0])
    assert out.held


def test_gain_switch_does_not_move_the_command():
    c = _ctrl()
    before = c.update(0.0, [0.1, 0.0], 0.0, 0.01).command
    c.set_gain(2 * K)
    np.testing.assert_array_equal(c.command, before)


def test_bad_gain_and_reference_are_refused_at_the_edge():
    c = _ctrl()
    with pytest.raises(ValueError):
        c.set_gain(np.full((2, 3), np.nan))
    with pytest.raises(ValueError):
        c.set_gain(np.ones((2, 4)))
    with pytest.raises(ValueError):
        c.set_reference([np.nan])
    np.testing.assert_array_equal(c.gain, K)


def test_update_before_start_is_a_clear_error():
    c = VelocityFormController(K, LOWER, UPPER)
    with pytest.raises(RuntimeError, match="start"):
        c.update(0.0, [0.0, 0.0], 0.0, 0.01)
