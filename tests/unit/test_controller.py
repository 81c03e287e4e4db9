"""The velocity-form law's integrator: integration, limits, anti-windup, held commands."""

import numpy as np
import pytest

from autopilot.controller import integrate_rate

LOWER, UPPER = np.array([-0.2, -1.0]), np.array([0.2, 1.0])
U0 = np.array([0.05, -0.1])


def test_zero_rate_leaves_the_command_where_the_actuator_is():
    u, held = integrate_rate(U0, np.zeros(2), 0.01, LOWER, UPPER)
    np.testing.assert_array_equal(u, U0)
    assert not held


def test_command_integrates_the_rate():
    K = np.array([[0.5, 0.0, -2.0], [0.0, 1.0, 0.1]])
    z = np.array([0.1, -0.2, 0.3])
    u, _ = integrate_rate(U0, -K @ z, 0.01, LOWER, UPPER)
    np.testing.assert_allclose(u, U0 - 0.01 * K @ z, rtol=0, atol=1e-15)


def test_clamping_at_the_limit_stops_windup_and_recovery_is_immediate():
    u = U0
    for _ in range(200):  # a persistent rate drives channel 0 into its upper limit
        u, _ = integrate_rate(u, np.array([1.0, 0.0]), 0.01, LOWER, UPPER)
    assert u[0] == pytest.approx(0.2)
    u, _ = integrate_rate(u, np.array([-1.0, 0.0]), 0.01, LOWER, UPPER)
    assert u[0] == pytest.approx(0.19)  # one step back, not the wound-up integral


@pytest.mark.parametrize("v,h", [((np.nan, 0.0), 0.01), ((0.0, np.inf), 0.01),
                                 ((0.1, 0.1), np.nan)])
def test_non_finite_rate_or_step_holds_the_last_good_command(v, h):
    u, held = integrate_rate(U0, np.array(v), h, LOWER, UPPER)
    assert held
    np.testing.assert_array_equal(u, U0)
