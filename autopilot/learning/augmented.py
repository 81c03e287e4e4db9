"""The augmented (PI) system of the velocity hold, its LQR-PI baseline and Kleinman's iteration.

Seed paper Section III-B, eqs. (15)-(20), with the corrections of ``docs/theory/irl.md`` section 1:

- plant ``x_p' = A_p x_p + B_p u``, ``y = C_p x_p``; tracking error ``e = y - y_cmd`` (13),
  its integral ``e_I`` (14); augmented state ``x = [x_p; e_I]`` with
  ``A = [[A_p, 0], [C_p, 0]]``, ``B = [[B_p], [0]]`` (15);
- for a constant ``y_cmd``, ``z = x' = [x_p'; e]`` and ``v = u'`` obey ``z' = A z + B v`` exactly
  (16): the reference drops out;
- the cost is ``J = int (z^T Q z + v^T R v) dt`` (the paper's eq. (17) writes ``u^T R u``: wrong);
- ``K = R^-1 B^T P = [K_P, K_I]`` with ``P`` from the ARE (19); the control ``v = -K z`` (18),
  integrated, is the LQR-PI law (20) ``u = u(t0) - K_P (x_p - x_p(t0)) - K_I (e_I - e_I(t0))``.

``A`` always has an eigenvalue at 0 (the integrator), so ``K0 = 0`` (the paper's Remark 11) is not
a stabilizing initial policy for the policy iteration.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla


@dataclass(frozen=True)
class AugmentedSystem:
    """``z' = A z + B v`` of eq. (16), built from ``(A_p, B_p, C_p)`` by :func:`augment`."""

    A: np.ndarray
    B: np.ndarray
    n: int  # plant states
    m: int  # inputs
    p: int  # outputs (tracked)
    C_p: np.ndarray = field(repr=False, default=None)

    @property
    def n_z(self) -> int:
        """Dimension of ``z`` (``n + p``)."""
        return self.n + self.p


def augment(A_p, B_p, C_p) -> AugmentedSystem:
    """Augmented matrices of eq. (15): ``A = [[A_p, 0], [C_p, 0]]``, ``B = [[B_p], [0]]``."""
    A_p = np.asarray(A_p, float)
    B_p = np.asarray(B_p, float)
    C_p = np.atleast_2d(np.asarray(C_p, float))
    n, m, p = A_p.shape[0], B_p.shape[1], C_p.shape[0]
    A = np.zeros((n + p, n + p))
    A[:n, :n] = A_p
    A[n:, :n] = C_p
    B = np.zeros((n + p, m))
    B[:n] = B_p
    return AugmentedSystem(A=A, B=B, n=n, m=m, p=p, C_p=C_p)


def lqr_pi(system: AugmentedSystem, Q, R) -> tuple[np.ndarray, np.ndarray]:
    """Model-based LQR-PI gain: ``P`` solves ARE (19), ``K = R^-1 B^T P`` (18).

    Returns ``(K, P)`` with ``K`` of shape ``(m, n + p)`` = ``[K_P, K_I]``.
    """
    P = sla.solve_continuous_are(system.A, system.B, np.asarray(Q, float), np.asarray(R, float))
    K = np.linalg.solve(R, system.B.T @ P)
    return K, 0.5 * (P + P.T)


def is_stabilizing(system: AugmentedSystem, K, margin: float = 0.0) -> bool:
    """True when ``A - B K`` is Hurwitz (all eigenvalues with real part < ``-margin``)."""
    eig = np.linalg.eigvals(system.A - system.B @ np.asarray(K, float))
    return bool(np.all(np.isfinite(eig)) and np.max(eig.real) < -margin)


def policy_cost_matrix(A, B, K, Q, R) -> np.ndarray:
    """``P_K`` solving the Lyapunov equation (8): ``(A-BK)^T P + P (A-BK) + Q + K^T R K = 0``."""
    K = np.asarray(K, float)
    Ak = A - B @ K
    P = sla.solve_continuous_lyapunov(Ak.T, -(Q + K.T @ R @ K))
    return 0.5 * (P + P.T)


def closed_loop_cost(system: AugmentedSystem, K, Q, R, Z0=None) -> float:
    """Cost ``J(K) = trace(P_K Z0)`` of ``v = -K z`` from initial states of covariance ``Z0``.

    ``Z0`` defaults to the identity (the average cost over unit initial conditions). Returns
    ``inf`` when ``K`` is not stabilizing.
    """
    if not is_stabilizing(system, K):
        return float("inf")
    P = policy_cost_matrix(system.A, system.B, K, Q, R)
    Z0 = np.eye(system.n_z) if Z0 is None else Z0
    return float(np.trace(P @ Z0))


def relative_cost_gap(system: AugmentedSystem, K, Q, R) -> float:
    """``(J(K) - J*) / J*`` with ``J*`` the LQR cost; ``inf`` for a non-stabilizing ``K``."""
    K_star, _ = lqr_pi(system, Q, R)
    j_star = closed_loop_cost(system, K_star, Q, R)
    return (closed_loop_cost(system, K, Q, R) - j_star) / j_star


def kleinman(system: AugmentedSystem, Q, R, K0, tol: float = 1e-12, max_iter: int = 50):
    """Kleinman's model-based policy iteration (the paper's Lemma 1, eq. (8)).

    ``P_i`` solves ``(A - B K_i)^T P_i + P_i (A - B K_i) + Q + K_i^T R K_i = 0`` and
    ``K_{i+1} = R^-1 B^T P_i``; stops when ``||P_i - P_{i-1}||_F <= tol ||P_i||_F``.
    Returns ``(K, P, K_history, P_history)``; ``K_history[0]`` is ``K0``.

    Raises ``ValueError`` when ``K0`` is not stabilizing (the iteration needs it).
    """
    K = np.asarray(K0, float)
    if not is_stabilizing(system, K):
        raise ValueError("K0 does not stabilize A - B K0 (Kleinman's iteration needs it)")
    Ks, Ps = [K], []
    for _ in range(max_iter):
        P = policy_cost_matrix(system.A, system.B, K, Q, R)
        Ps.append(P)
        K = np.linalg.solve(R, system.B.T @ P)
        Ks.append(K)
        if len(Ps) > 1 and np.linalg.norm(Ps[-1] - Ps[-2]) <= tol * np.linalg.norm(P):
            break
    return K, Ps[-1], Ks, Ps


def dc_gain(A_p, B_p, C_p) -> np.ndarray:
    """Steady-state gain ``G(0) = -C_p A_p^-1 B_p`` (p x m) of a stable plant."""
    return -np.atleast_2d(C_p) @ np.linalg.solve(A_p, B_p)


def integral_only_gain(dc_gain_pm, n: int, rate_rad_s: float = 0.01) -> np.ndarray:
    """A conservative integral-only initial gain ``K0 = [0, K_I]`` for a stable plant.

    With ``u = -K_I e_I`` and a slow loop, ``e_I' ~ G(0) u`` so the integrator pole moves to
    about ``-rate_rad_s`` when ``K_I = rate * G(0)^+`` (the right sign is the whole model
    knowledge needed). On the VFA at eta = 5 deg, 0.01 rad/s gives a closed-loop slowest pole
    of -0.0092 rad/s; much faster integral action destabilizes the light phugoid.
    """
    G = np.atleast_2d(np.asarray(dc_gain_pm, float))
    p, m = G.shape
    K = np.zeros((m, n + p))
    K[:, n:] = rate_rad_s * np.linalg.pinv(G)
    return K
