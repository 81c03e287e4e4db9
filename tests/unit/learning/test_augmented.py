"""The augmented system, the LQR-PI baseline and Kleinman's iteration against known answers."""

import numpy as np
import pytest

from autopilot.learning.augmented import (
    augment,
    closed_loop_cost,
    dc_gain,
    integral_only_gain,
    is_stabilizing,
    kleinman,
    lqr_pi,
    relative_cost_gap,
)
from autopilot.learning.presets import default_weights

from .vfa import design_matrices, system


def test_augmented_matrices_follow_eq_15():
    A_p = np.array([[-1.0, 2.0], [0.0, -3.0]])
    B_p = np.array([[0.0], [1.0]])
    C_p = np.array([[1.0, 0.0]])
    s = augment(A_p, B_p, C_p)
    np.testing.assert_array_equal(s.A, [[-1, 2, 0], [0, -3, 0], [1, 0, 0]])
    np.testing.assert_array_equal(s.B, [[0], [1], [0]])
    assert (s.n, s.m, s.p, s.n_z) == (2, 1, 1, 3)


def test_scalar_lqr_matches_its_closed_form():
    # x' = a x + b u, cost q x^2 + r u^2: P = r (a + sqrt(a^2 + b^2 q / r)) / b^2.
    a, b, q, r = 0.5, 2.0, 3.0, 0.7
    from autopilot.learning.augmented import AugmentedSystem

    s = AugmentedSystem(A=np.array([[a]]), B=np.array([[b]]), n=1, m=1, p=0)
    K, P = lqr_pi(s, [[q]], [[r]])
    p_exact = r * (a + np.sqrt(a**2 + b**2 * q / r)) / b**2
    assert P[0, 0] == pytest.approx(p_exact, rel=1e-12)
    assert K[0, 0] == pytest.approx(b * p_exact / r, rel=1e-12)


def test_vfa_augmented_a_has_the_integrator_eigenvalue_at_zero():
    eig = np.linalg.eigvals(system().A)
    assert np.min(np.abs(eig)) < 1e-12
    assert not is_stabilizing(system(), np.zeros((2, 7)))


def test_kleinman_converges_to_the_riccati_gain():
    s = system()
    Q, R = default_weights()
    K_star, P_star = lqr_pi(s, Q, R)
    K0, _ = lqr_pi(s, Q, 100 * R)
    K, P, Ks, Ps = kleinman(s, Q, R, K0)
    assert np.linalg.norm(K - K_star) / np.linalg.norm(K_star) < 1e-10
    assert len(Ks) <= 12
    # monotone: P_{i+1} <= P_i (Lemma 1 (ii))
    for P_a, P_b in zip(Ps, Ps[1:], strict=False):
        assert np.min(np.linalg.eigvalsh(P_a - P_b)) > -1e-8 * np.linalg.norm(P_a)


def test_kleinman_refuses_a_non_stabilizing_start():
    s = system()
    Q, R = default_weights()
    with pytest.raises(ValueError, match="stabilize"):
        kleinman(s, Q, R, np.zeros((2, 7)))


def test_integral_only_gain_stabilizes_the_open_loop_stable_vfa():
    A_p, B_p, C_p = design_matrices()
    K0 = integral_only_gain(dc_gain(A_p, B_p, C_p), 6, rate_rad_s=0.01)
    assert np.all(K0[:, :6] == 0) and np.any(K0[:, 6])
    assert is_stabilizing(system(), K0)


def test_cost_gap_is_zero_for_the_lqr_gain_and_infinite_for_an_unstable_one():
    s = system()
    Q, R = default_weights()
    K_star, P_star = lqr_pi(s, Q, R)
    assert closed_loop_cost(s, K_star, Q, R) == pytest.approx(np.trace(P_star), rel=1e-9)
    assert abs(relative_cost_gap(s, K_star, Q, R)) < 1e-10
    assert relative_cost_gap(s, np.zeros((2, 7)), Q, R) == float("inf")
