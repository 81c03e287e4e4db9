"""Learning episodes on the LINEAR VFA design model, simulated exactly (test helper).

Algorithm 1: ``z' = A z + B v``, ``v = -K0 z + e(t)``. Algorithm 2: the 25-state loop
``w = [x_p' (6), e (1), zeta_u' (12), zeta_y' (6)]`` with ``v = -K_bar0 z_bar + e(t)``; the
filters may start cold (zero states while ``u`` and ``V`` sit at trim values), which creates the
parameterization transient that the protocol discards.
"""

from __future__ import annotations

import numpy as np

from autopilot.learning.accumulator import accumulate
from autopilot.learning.augmented import AugmentedSystem

from .linear_sim import simulate

U_TRIM = np.array([0.02655, -0.00250])  # delta_ao, delta_ec at eta = 5 deg (rad)
V_TRIM_FT_S = 68.0


def algorithm1_data(system: AugmentedSystem, K0, settings, seed: int, excitation=None):
    ex = excitation if excitation is not None else settings.excitation(system.m, seed)
    n_steps = settings.n_intervals * settings.samples_per_interval
    t, Z = simulate(system.A - system.B @ K0, system.B, np.zeros(system.n_z), ex,
                    settings.sample_step_s, n_steps)
    V = -Z @ np.asarray(K0).T + ex(t)
    return accumulate(Z, V, settings.samples_per_interval, settings.sample_step_s,
                      settings.quadrature)


def output_feedback_loop(A_p, B_p, C_p, Af, b):
    """``(F0, G0, S)``: ``w' = F0 w + G0 v`` and ``z_bar = S w``."""
    n, m = B_p.shape
    nf = Af.shape[0]
    n_w = n + 1 + (m + 1) * nf
    F0 = np.zeros((n_w, n_w))
    G0 = np.zeros((n_w, m))
    F0[:n, :n] = A_p
    G0[:n] = B_p
    F0[n, :n] = C_p[0]
    for i in range(m):
        sl = slice(n + 1 + i * nf, n + 1 + (i + 1) * nf)
        F0[sl, sl] = Af
        G0[sl, i] = b
    sl = slice(n + 1 + m * nf, n_w)
    F0[sl, sl] = Af
    F0[sl, :n] = np.outer(b, C_p[0])
    S = np.zeros(((m + 1) * nf + 1, n_w))
    S[: (m + 1) * nf, n + 1:] = np.eye((m + 1) * nf)
    S[-1, n] = 1.0
    return F0, G0, S


def algorithm2_data(A_p, B_p, C_p, Af, b, K_bar0, settings, seed: int, cold_filters: bool):
    F0, G0, S = output_feedback_loop(A_p, B_p, C_p, Af, b)
    ex = settings.excitation(B_p.shape[1], seed)
    n, nf = A_p.shape[0], Af.shape[0]
    w0 = np.zeros(F0.shape[0])
    if cold_filters:  # zeta = 0 while u, V sit at trim: zeta' = b * signal at t = 0
        w0[n + 1: n + 1 + nf] = b * U_TRIM[0]
        w0[n + 1 + nf: n + 1 + 2 * nf] = b * U_TRIM[1]
        w0[n + 1 + 2 * nf:] = b * V_TRIM_FT_S
    h = settings.sample_step_s
    n_discard = int(round(settings.discard_s / h))
    n_steps = n_discard + settings.n_intervals * settings.samples_per_interval
    t, W = simulate(F0 - G0 @ K_bar0 @ S, G0, w0, ex, h, n_steps)
    Zb = W @ S.T
    V = -Zb @ np.asarray(K_bar0).T + ex(t)
    return accumulate(Zb[n_discard:], V[n_discard:], settings.samples_per_interval, h,
                      settings.quadrature)


def output_feedback_cost(A_p, B_p, C_p, Af, b, K_bar, Q, R, M_bar):
    """Closed-loop cost of ``v = -K_bar z_bar`` on the linear plant from unit-covariance
    ``z_bar(0)`` consistent with the parameterization (``z(0) = M_bar z_bar(0)``); ``inf`` if
    the 25-state loop is unstable. Comparable with ``trace(M_bar^T P* M_bar)``."""
    import scipy.linalg as sla

    F0, G0, S = output_feedback_loop(A_p, B_p, C_p, Af, b)
    F = F0 - G0 @ K_bar @ S
    if np.max(np.linalg.eigvals(F).real) >= 0:
        return float("inf")
    n = A_p.shape[0]
    Cz = np.zeros((n + 1, F.shape[0]))
    Cz[:, : n + 1] = np.eye(n + 1)
    Qw = Cz.T @ Q @ Cz + S.T @ K_bar.T @ R @ K_bar @ S
    Pw = sla.solve_continuous_lyapunov(F.T, -Qw)
    T = np.zeros((F.shape[0], S.shape[0]))  # w(0) = T z_bar(0)
    T[: n + 1] = M_bar
    T[n + 1:] = np.eye(S.shape[0])[: S.shape[0] - 1]
    return float(np.trace(T.T @ Pw @ T))
