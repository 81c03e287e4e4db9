"""Algorithm 2 (output feedback through the state parameterization) on the linear VFA."""

import dataclasses

import numpy as np
import pytest

from autopilot.learning.algorithm2 import (
    ParameterizationFilters,
    filter_realization,
    learn_output_feedback,
    measured_cost,
    model_cost,
    output_feedback_cost,
    parameterization_matrices,
)
from autopilot.learning.augmented import lqr_pi
from autopilot.learning.presets import ALGORITHM2, PAPER_ALGORITHM2, default_weights

from .episodes import algorithm2_data
from .vfa import design_matrices, system

Q, R = default_weights()
Q_E = np.diag([0, 0, 0, 0, 0, 0, 1.0])  # the z-space cost equal to measured_cost(6, 2, 1)


def _setup(realization="scaled_companion"):
    A_p, B_p, C_p = design_matrices()
    Af, b = filter_realization(6, -5.0, realization)
    par = parameterization_matrices(A_p, B_p, C_p, Af, b)
    K0 = lqr_pi(system(), Q, 100 * R)[0]
    return A_p, B_p, C_p, Af, b, par, K0 @ par.M_bar


@pytest.mark.parametrize("realization", ["scaled_companion", "companion", "chain"])
def test_filters_have_the_requested_observer_poles(realization):
    Af, b = filter_realization(6, -5.0, realization)
    np.testing.assert_allclose(np.poly(Af), np.poly(np.full(6, -5.0)), rtol=1e-9)
    ctrb = np.column_stack([np.linalg.matrix_power(Af, k) @ b for k in range(6)])
    assert np.linalg.matrix_rank(ctrb) == 6


def test_scaled_companion_realization_has_entries_of_order_the_pole():
    Af, b = filter_realization(6, -5.0)
    assert np.max(np.abs(Af)) <= 20 * 5.0 and np.max(np.abs(b)) == 5.0
    Ac, _ = filter_realization(6, -5.0, "companion")
    assert np.max(np.abs(Ac)) == pytest.approx(6 * 5.0**5)  # coefficient of s^1 in (s+5)^6


def test_parameterization_reconstructs_the_state_after_the_transient():
    A_p, B_p, C_p, Af, b, par, _ = _setup()
    # M Af = A_o M and M b = g (Lemma 2's construction)
    A_o = A_p - np.outer(par.L, C_p[0])
    # a 6-fold pole moves by (1e-10)^(1/6) under round-off: compare the polynomial instead
    np.testing.assert_allclose(np.poly(A_o), np.poly(Af), rtol=1e-6)
    Mu1 = par.M_u[:, :6]
    np.testing.assert_allclose(Mu1 @ Af, A_o @ Mu1, atol=1e-8 * np.abs(A_o @ Mu1).max())
    np.testing.assert_allclose(Mu1 @ b, B_p[:, 0], atol=1e-10)


def test_online_filters_match_the_parameterization_on_a_simulated_response():
    A_p, B_p, C_p, Af, b, par, _ = _setup()
    import scipy.linalg as sla

    dt, n_steps = 1e-3, 12000
    filt = ParameterizationFilters(6, 2, 1)
    filt.reset([0.0, 0.0], [0.0])
    x = np.zeros(6)
    Ad = sla.expm(np.block([[A_p, B_p], [np.zeros((2, 8))]]) * dt)
    for k in range(n_steps):
        u = np.array([1e-3 * np.sin(0.7 * k * dt), 2e-3 * np.cos(1.3 * k * dt)])
        x = (Ad @ np.concatenate([x, u]))[:6]  # zero-order hold: u held over each step
        filt.step(u, C_p @ x, dt)  # FOH filter: close to ZOH at 1 ms for these slow inputs
    est = par.estimate_state(filt.zeta_u, filt.zeta_y)
    assert np.linalg.norm(est - x) < 1e-3 * np.linalg.norm(x)
    assert filt.z_bar(0.0).shape == (19,)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fixed_protocol_learns_k_lqr_m_bar_with_the_papers_q_bar(seed):
    A_p, B_p, C_p, Af, b, par, Kb0 = _setup()
    K_lqr, P_lqr = lqr_pi(system(), Q, R)
    data = algorithm2_data(A_p, B_p, C_p, Af, b, Kb0, ALGORITHM2, seed, cold_filters=False)
    r = learn_output_feedback(data, model_cost(Q, par.M_bar), R, Kb0, max_iter=40)
    assert r.accepted, r.reason
    assert (r.rank, r.n_unknowns) == (228, 228)
    target = K_lqr @ par.M_bar
    assert np.linalg.norm(r.K - target) / np.linalg.norm(target) <= 1e-4
    J = output_feedback_cost(A_p, B_p, C_p, Af, b, r.K, Q, R, par.M_bar)
    J_star = np.trace(par.M_bar.T @ P_lqr @ par.M_bar)
    assert np.isfinite(J) and (J - J_star) / J_star <= 1e-6


def test_model_free_cost_on_the_error_learns_its_lqr_answer():
    A_p, B_p, C_p, Af, b, par, Kb0 = _setup()
    K_e, P_e = lqr_pi(system(), Q_E, R)
    np.testing.assert_allclose(measured_cost(6, 2, 1), model_cost(Q_E, par.M_bar), atol=1e-12)
    data = algorithm2_data(A_p, B_p, C_p, Af, b, Kb0, ALGORITHM2, 1, cold_filters=False)
    r = learn_output_feedback(data, measured_cost(6, 2, 1), R, Kb0, max_iter=40)
    assert r.accepted, r.reason
    target = K_e @ par.M_bar
    assert np.linalg.norm(r.K - target) / np.linalg.norm(target) <= 1e-4
    J = output_feedback_cost(A_p, B_p, C_p, Af, b, r.K, Q_E, R, par.M_bar)
    J_star = np.trace(par.M_bar.T @ P_e @ par.M_bar)
    assert (J - J_star) / J_star <= 1e-6


def test_cold_filters_need_the_transient_discarded():
    # Filters started at zero while V = 68 ft/s: x_p - M zeta decays like (5t)^5 exp(-5t).
    A_p, B_p, C_p, Af, b, par, Kb0 = _setup()
    K_lqr, _ = lqr_pi(system(), Q, R)
    target = K_lqr @ par.M_bar
    loud = dataclasses.replace(ALGORITHM2, excitation_rms=1e-2)
    errs = {}
    for discard in (0.0, 7.5):
        settings = dataclasses.replace(loud, discard_s=discard)
        data = algorithm2_data(A_p, B_p, C_p, Af, b, Kb0, settings, 0, cold_filters=True)
        r = learn_output_feedback(data, model_cost(Q, par.M_bar), R, Kb0, max_iter=40)
        errs[discard] = (np.linalg.norm(r.K - target) / np.linalg.norm(target)
                         if r.accepted else np.inf)
    assert errs[7.5] <= 1e-4
    assert errs[0.0] > 100 * errs[7.5]


def test_papers_protocol_fails_as_the_notes_report():
    # N = 400, dT = 0.02 s from t = 0 with cold filters and the paper's excitation (eq. (38)):
    # the parameterization transient and an 8 s window for a phugoid of period 8.4 s. With a
    # stabilizing K_bar0 (the paper's K0 = 0 is rejected outright) the result is either
    # rejected by the checks or far from K_lqr M_bar.
    A_p, B_p, C_p, Af, b, par, _ = _setup("companion")
    K0 = lqr_pi(system(), Q, 100 * R)[0]
    Kb0 = K0 @ par.M_bar
    K_lqr, _ = lqr_pi(system(), Q, R)
    target = K_lqr @ par.M_bar
    failures = 0
    for seed in range(3):
        data = algorithm2_data(A_p, B_p, C_p, Af, b, Kb0, PAPER_ALGORITHM2, seed,
                               cold_filters=True)
        r = learn_output_feedback(data, model_cost(Q, par.M_bar), R, Kb0, max_iter=40)
        err = np.linalg.norm(r.K - target) / np.linalg.norm(target) if r.K is not None else 1
        failures += (not r.accepted) or err > 1e-2
    assert failures == 3
    r0 = learn_output_feedback(data, model_cost(Q, par.M_bar), R, np.zeros((2, 19)))
    assert r0.reason_code == "k0_not_admissible"
