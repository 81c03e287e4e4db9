"""Learning episodes on the LINEAR VFA design model, simulated exactly (test helper).

Algorithm 1: ``z' = A z + B v``, ``v = -K0 z + e(t)``. Algorithm 2: the 25-state loop
``w = [x_p' (6), e (1), zeta_u' (12), zeta_y' (6)]`` with ``v = -K_bar0 z_bar + e(t)``; the
filters may start cold (zero states while ``u`` and ``V`` sit at trim values), which creates the
parameterization transient that the protocol discards.
"""

from __future__ import annotations

import numpy as np

from autopilot.learning.accumulator import accumulate
from autopilot.learning.algorithm2 import output_feedback_loop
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
