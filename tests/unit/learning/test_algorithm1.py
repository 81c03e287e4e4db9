"""Algorithm 1 on the VFA design model at eta = 5 deg (plant_sim's linearization), exact data."""

import numpy as np
import pytest

from autopilot.learning import checks
from autopilot.learning.algorithm1 import learn_state_feedback
from autopilot.learning.augmented import dc_gain, integral_only_gain, lqr_pi
from autopilot.learning.excitation import sum_of_sines
from autopilot.learning.presets import ALGORITHM1, default_weights
from autopilot.learning.reference import naive_policy_iteration
from autopilot.learning.results import GainHolder

from .episodes import algorithm1_data
from .vfa import design_matrices, system

Q, R = default_weights()


def _detuned_k0():
    return lqr_pi(system(), Q, 100 * R)[0]  # a conservative stabilizing gain


def _rel(K, K_ref):
    return np.linalg.norm(K - K_ref) / np.linalg.norm(K_ref)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_good_defaults_learn_the_riccati_gain_to_1e_6(seed):
    s = system()
    K_lqr, P_lqr = lqr_pi(s, Q, R)
    K0 = _detuned_k0()
    result = learn_state_feedback(algorithm1_data(s, K0, ALGORITHM1, seed), Q, R, K0,
                                  tol=ALGORITHM1.tol, max_iter=ALGORITHM1.max_iter)
    assert result.accepted, result.reason
    assert _rel(result.K, K_lqr) <= 1e-6
    assert _rel(result.P, P_lqr) <= 1e-6
    assert (result.rank, result.n_unknowns) == (42, 42)
    assert result.iterations <= 12
    assert result.residual < 1e-8 and np.isfinite(result.condition_number)


def test_history_starts_at_k0_and_ends_at_the_result():
    s = system()
    K0 = _detuned_k0()
    r = learn_state_feedback(algorithm1_data(s, K0, ALGORITHM1, 0), Q, R, K0)
    assert len(r.K_history) == r.iterations + 1 and len(r.P_history) == r.iterations
    np.testing.assert_array_equal(r.K_history[0], K0)
    np.testing.assert_array_equal(r.K_history[-1], r.K)
    np.testing.assert_array_equal(r.P_history[-1], r.P)


def test_operator_solve_equals_the_straightforward_lstsq_solver():
    s = system()
    K0 = _detuned_k0()
    data = algorithm1_data(s, K0, ALGORITHM1, 4)
    fast = learn_state_feedback(data, Q, R, K0)
    K_naive, P_naive, it = naive_policy_iteration(data, Q, R, K0)
    assert _rel(fast.K, K_naive) < 1e-9 and _rel(fast.P, P_naive) < 1e-9
    assert it == fast.iterations


def test_integral_only_start_converges_with_more_iterations():
    s = system()
    K_lqr, _ = lqr_pi(s, Q, R)
    K0 = integral_only_gain(dc_gain(*design_matrices()), 6, rate_rad_s=0.01)
    r = learn_state_feedback(algorithm1_data(s, K0, ALGORITHM1, 0), Q, R, K0, max_iter=40)
    assert r.accepted, r.reason
    assert _rel(r.K, K_lqr) <= 1e-5
    assert 12 < r.iterations <= 40


def test_identical_excitation_on_both_inputs_is_rejected_for_rank_and_keeps_the_gain():
    s = system()
    K0 = _detuned_k0()
    ex = sum_of_sines(2, seed=0, identical_channels=True)
    data = algorithm1_data(s, K0, ALGORITHM1, 0, excitation=ex)
    holder = GainHolder(K0)
    r = learn_state_feedback(data, Q, R, K0)
    assert not r.accepted and r.reason_code == checks.RANK_DEFICIENT
    assert (r.rank, r.n_unknowns) == (35, 42)
    assert "rank 35 of 42" in r.reason
    assert not holder.offer(r)
    np.testing.assert_array_equal(holder.K, K0)


def test_k0_zero_is_rejected_with_a_reason_and_keeps_the_gain():
    s = system()
    K_good = _detuned_k0()
    data = algorithm1_data(s, K_good, ALGORITHM1, 0)
    holder = GainHolder(K_good)
    r = learn_state_feedback(data, Q, R, np.zeros((2, 7)))
    assert not r.accepted and r.reason_code == checks.K0_NOT_ADMISSIBLE
    assert "integrator eigenvalue at 0" in r.reason
    assert not holder.offer(r)
    np.testing.assert_array_equal(holder.K, K_good)


def test_proportional_only_k0_is_rejected_too():
    K0 = _detuned_k0().copy()
    K0[:, 6] = 0.0
    data = algorithm1_data(system(), _detuned_k0(), ALGORITHM1, 0)
    r = learn_state_feedback(data, Q, R, K0)
    assert r.reason_code == checks.K0_NOT_ADMISSIBLE and "K_I = 0" in r.reason


def test_nan_in_the_data_is_rejected_and_keeps_the_gain():
    s = system()
    K0 = _detuned_k0()
    data = algorithm1_data(s, K0, ALGORITHM1, 0)
    data.I_zv[17, 3] = np.nan
    holder = GainHolder(K0)
    r = learn_state_feedback(data, Q, R, K0)
    assert not r.accepted and r.reason_code == checks.NON_FINITE
    assert not holder.offer(r)
    np.testing.assert_array_equal(holder.K, K0)


def test_data_showing_a_destabilizing_k0_are_rejected():
    # Wrong-sign integral action: A - B K0 has an unstable real pole (about +0.01 rad/s); the
    # data of the (slowly diverging) loop give a P_0 that is not positive semidefinite.
    s = system()
    K_bad = -integral_only_gain(dc_gain(*design_matrices()), 6, rate_rad_s=0.01)
    assert np.max(np.linalg.eigvals(s.A - s.B @ K_bad).real) > 0
    r = learn_state_feedback(algorithm1_data(s, K_bad, ALGORITHM1, 0), Q, R, K_bad)
    assert not r.accepted and r.reason_code == checks.K0_NOT_STABILIZING
    assert "not stabilizing" in r.reason


def test_iteration_limit_gives_a_non_convergence_rejection():
    s = system()
    K0 = _detuned_k0()
    r = learn_state_feedback(algorithm1_data(s, K0, ALGORITHM1, 0), Q, R, K0, max_iter=3)
    assert not r.accepted and r.reason_code == checks.NOT_CONVERGED
    assert r.iterations == 3 and len(r.K_history) == 4


def test_too_few_intervals_are_rejected():
    s = system()
    K0 = _detuned_k0()
    data = algorithm1_data(s, K0, ALGORITHM1, 0).rows(0, 30)
    r = learn_state_feedback(data, Q, R, K0)
    assert r.reason_code == checks.NOT_ENOUGH_DATA
