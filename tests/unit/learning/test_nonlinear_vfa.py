"""Acceptance on the NONLINEAR VFA at the eta = 5 deg trim (plant_sim's model), 10 seeds each.

Full-state (Algorithm 1) or V-and-actuator (Algorithm 2) samples every 1 ms from RK4 on
``plant_sim.model.state_derivative`` (exact state derivatives), default excitation around
the trim, stabilizing initial gain; the learned gains are judged by their closed-loop cost on
plant_sim's linearization against the LQR cost. The figures are printed (``pytest -s``).
"""

import dataclasses

import numpy as np

from autopilot.learning.accumulator import accumulate
from autopilot.learning.algorithm1 import learn_state_feedback
from autopilot.learning.algorithm2 import (
    filter_realization,
    learn_output_feedback,
    measured_cost,
    model_cost,
    output_feedback_cost,
    parameterization_matrices,
)
from autopilot.learning.augmented import is_stabilizing, lqr_pi, relative_cost_gap
from autopilot.learning.presets import ALGORITHM1, ALGORITHM2, default_weights

from .nonlinear_sim import run_algorithm1, run_algorithm2
from .vfa import ETA_RAD, design_matrices, system

SEEDS = range(10)
Q, R = default_weights()


def test_algorithm1_on_the_nonlinear_plant_meets_the_cost_bars():
    s = system()
    K_lqr, _ = lqr_pi(s, Q, R)
    K0 = lqr_pi(s, Q, 100 * R)[0]
    assert relative_cost_gap(s, K0, Q, R) > 1.0  # 3.08: the runs start far from the optimum
    gaps, errs = [], []
    for seed in SEEDS:
        ex = ALGORITHM1.excitation(2, seed)
        t, Z, V = run_algorithm1(K0, ex, ALGORITHM1.window_s, ETA_RAD, ALGORITHM1.sample_step_s)
        data = accumulate(Z, V, ALGORITHM1.samples_per_interval, ALGORITHM1.sample_step_s)
        r = learn_state_feedback(data, Q, R, K0, tol=ALGORITHM1.tol,
                                 max_iter=ALGORITHM1.max_iter)
        assert r.accepted, f"seed {seed}: {r.reason}"
        assert is_stabilizing(s, r.K), f"seed {seed}"
        gaps.append(relative_cost_gap(s, r.K, Q, R))
        errs.append(np.linalg.norm(r.K - K_lqr) / np.linalg.norm(K_lqr))
    print("\nAlgorithm 1, nonlinear VFA: cost gaps", " ".join(f"{g:.2e}" for g in gaps))
    print("  gain errors", " ".join(f"{e:.2e}" for e in errs))
    print(f"  median gap {np.median(gaps):.2e}, worst {np.max(gaps):.2e}")
    # the learning issue's bars were 1e-3 (median) and 1e-2 (worst); measured 3.0e-6 and
    # 5.1e-4 (gaps 1.2e-7 .. 5.1e-4 over the 10 seeds): 10x those
    assert np.median(gaps) <= 3e-5
    assert np.max(gaps) <= 5e-3


def test_algorithm2_on_the_nonlinear_plant_from_v_and_actuators_only():
    # The filters start at their steady state at trim (no parameterization transient, so the
    # discard of a cold start is not needed). The data are z_bar = [zeta_u'; zeta_y'; e] from
    # the actuator positions and V only. Costs: the paper's Q_bar = M_bar^T Q M_bar (weights
    # computed offline from the model) is the bar; the model-free cost on e is reported, and
    # whatever it accepts must stabilize.
    A_p, B_p, C_p = design_matrices()
    s = system()
    Af, b = filter_realization(6, ALGORITHM2.observer_pole_rad_s, ALGORITHM2.realization)
    M_bar = parameterization_matrices(A_p, B_p, C_p, Af, b).M_bar
    Kb0 = lqr_pi(s, Q, 100 * R)[0] @ M_bar
    Q_e = np.diag([0, 0, 0, 0, 0, 0, 1.0])
    cases = {"paper Q_bar": (model_cost(Q, M_bar), Q), "measured e": (measured_cost(6, 2, 1), Q_e)}
    J_star = {c: np.trace(M_bar.T @ lqr_pi(s, Qz, R)[1] @ M_bar) for c, (_, Qz) in cases.items()}
    gaps = {c: [] for c in cases}
    settings = dataclasses.replace(ALGORITHM2, discard_s=0.0)
    for seed in SEEDS:
        ex = settings.excitation(2, seed)
        t, Zb, V = run_algorithm2(Kb0, ex, settings.window_s, ETA_RAD, Af, b,
                                  settings.sample_step_s, steady_filters=True)
        data = accumulate(Zb, V, settings.samples_per_interval, settings.sample_step_s)
        for case, (Q_bar, Qz) in cases.items():
            r = learn_output_feedback(data, Q_bar, R, Kb0, tol=settings.tol,
                                      max_iter=settings.max_iter)
            if not r.accepted:
                gaps[case].append(float("nan"))
                continue
            J = output_feedback_cost(A_p, B_p, C_p, Af, b, r.K, Qz, R, M_bar)
            assert np.isfinite(J), f"{case}, seed {seed}: accepted but not stabilizing"
            gaps[case].append((J - J_star[case]) / J_star[case])
    for case, g in gaps.items():
        print(f"\nAlgorithm 2 ({case}), nonlinear VFA: cost gaps (nan = rejected)",
              " ".join(f"{x:.2e}" for x in g))
    # From Kb0 = K_lqr(Q, 100 R) M_bar: gap 0.45 on the paper's cost, 4.2 on e's.
    paper = np.array(gaps["paper Q_bar"])
    assert np.all(np.isfinite(paper)), "every seed must give an accepted, stabilizing gain"
    print(f"  paper Q_bar: median {np.median(paper):.2e}, worst {np.max(paper):.2e}")
    # the learning issue's bar: median 1e-2; measured median 1.4e-4, worst 3.0e-3
    assert np.median(paper) <= 1.5e-3 and np.max(paper) <= 3e-2
    # The model-free cost on e: measured 5 of the 10 seeds accepted (1, 2, 4, 5, 9; the
    # others rejected), gaps 4.9e-7 .. 1.8e-3, median 7.7e-5. A case that rejected every
    # seed passed before; not here.
    measured = np.array(gaps["measured e"])
    accepted = measured[np.isfinite(measured)]
    assert len(accepted) >= 4, measured
    assert np.median(accepted) <= 8e-4 and np.max(accepted) <= 2e-2, accepted
