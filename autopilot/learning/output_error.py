"""Output-error identification on antithetic windows (issue 15: learning on noisy sensors).

Not the paper's method: a data-driven alternative for the noisy sensors the paper's IRL
cannot use (``docs/learning/noisy-sensors.md``). Two learning windows are flown from the same
steady flight with mirrored excitations ``+w`` and ``-w``; their **odd part**

    y_odd = (y(+w) - y(-w)) / 2,    u_odd = (u(+w) - u(-w)) / 2

keeps the plant's linear response whole and cancels its even-order response (the
quadratic terms of the nonlinear plant, the trim's shift under excitation, the sensors'
offsets), while the two windows' noises add (variance halved). On it the model
``x' = A x + B u`` is fitted by **output error**, the maximum-likelihood estimate under white
Gaussian sensor noise: ``x0`` and the entries of ``[A B]`` in the rows a learner does not
know (``rows``; the kinematic rows are given) minimize

    sum_k || W^(1/2) (y_k - C_y x_k(theta)) ||^2,    x(0) = x0,

with ``C_y`` reading the states and the derivative channels ``A x + B u`` (an
accelerometer's V', a vertical-speed sensor's h'). The inputs are piecewise linear between
samples (the plant's actuators ramp each command over its period), so the simulation is
exact with a first-order hold. Levenberg-Marquardt on the sensitivity equations
``S' = A S + (dA/dtheta) x + (dB/dtheta) u``, integrated together with the state.
``covariance`` is ``(J^T W J)^-1``: what the data say about the estimate (its Cramer-Rao
bound at the estimate), used to judge a result by its own data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla


@dataclass(frozen=True)
class OutputErrorFit:
    """The fit: ``A``, ``B`` (the given rows as given), ``x0``, the weighted cost at the
    start and at the end, ``iterations``, ``covariance`` of the fitted entries (row by row
    over ``rows``, each row's columns ``[A | B]``), ``reason`` empty when it converged."""

    A: np.ndarray
    B: np.ndarray
    x0: np.ndarray
    cost_start: float
    cost: float
    iterations: int
    covariance: np.ndarray
    n_samples: int
    reason: str = ""

    @property
    def ok(self) -> bool:
        return not self.reason


def odd_part(y_plus, u_plus, y_minus, u_minus) -> tuple[np.ndarray, np.ndarray]:
    """``((y+ - y-) / 2, (u+ - u-) / 2)``: the odd part of two mirrored windows (module
    docstring); ``ValueError`` when their shapes differ."""
    yp, ym, up, um = (np.asarray(a, float) for a in (y_plus, y_minus, u_plus, u_minus))
    if yp.shape != ym.shape or up.shape != um.shape or len(yp) != len(up):
        raise ValueError(f"mirrored windows differ in shape: {yp.shape} {ym.shape} "
                         f"{up.shape} {um.shape}")
    return (yp - ym) / 2, (up - um) / 2


def foh(A, B, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First-order-hold discretization: ``x_{k+1} = Ad x_k + P0 u_k + P1 u_{k+1}`` exact for
    ``x' = A x + B u`` with ``u`` linear over each step of ``h``."""
    n, m = np.shape(B)
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n], big[:n, n:n + m] = A, B
    big[n:n + m, n + m:] = np.eye(m) / h
    E = sla.expm(big * h)
    Ad, G0, G1 = E[:n, :n], E[:n, n:n + m], E[:n, n + m:]
    return Ad, G0 - G1, G1


def simulate(A, B, x0, u, h: float) -> np.ndarray:
    """``x_k`` for ``k = 0..len(u)-1`` from ``x0`` (first-order hold on ``u``)."""
    Ad, P0, P1 = foh(A, B, h)
    f = u @ P0.T
    f[:-1] += u[1:] @ P1.T
    x = np.empty((len(u), len(x0)))
    x[0] = x0
    for k in range(len(u) - 1):
        x[k + 1] = Ad @ x[k] + f[k]
    return x


def outputs(A, B, x, u, derivative_rows) -> np.ndarray:
    """What the sensors read of ``x``: the states, then ``(A x + B u)[derivative_rows]``."""
    xdot = x @ A.T + u @ B.T
    return np.hstack([x, xdot[:, list(derivative_rows)]])


def _sensitivities(A, x, u, rows, h: float) -> np.ndarray:
    """``d x_k / d(theta, x0)``: shape ``(N, n, p + n)``; all at once (one recursion of an
    ``n x (p + n)`` matrix, forcing held first-order like the inputs)."""
    n, m = A.shape[0], u.shape[1]
    cols = n + m
    p = len(rows) * cols
    xu = np.hstack([x, u])
    Ad, P0, P1 = foh(A, np.eye(n), h)
    # forcing of parameter j = (row i, column c): e_i * xu_c
    F = np.zeros((len(u), n, p + n))
    for a, i in enumerate(rows):
        F[:, i, a * cols:(a + 1) * cols] = xu
    S = np.empty((len(u), n, p + n))
    S[0] = 0.0
    S[0, :, p:] = np.eye(n)
    for k in range(len(u) - 1):
        S[k + 1] = Ad @ S[k] + P0 @ F[k] + P1 @ F[k + 1]
    return S, F


def fit_output_error(y, u, A0, B0, *, rows, derivative_rows, std, h: float,
                     max_iter: int = 30, rel_tol: float = 1e-7) -> OutputErrorFit:
    """Levenberg-Marquardt output error (module docstring) from the model ``(A0, B0)``.

    ``y``: ``(N, n + len(derivative_rows))`` readings, NaN where a channel was not read at
    that instant; ``u``: ``(N, m)`` inputs at the same instants, ``h`` apart; ``std``: each
    channel's noise std (the weights ``1 / std^2``).
    Converged when an iteration lowers the cost by at most ``rel_tol`` of it. Never raises
    on data: a fit that cannot proceed says why in ``reason``.
    """
    y, u = np.asarray(y, float), np.asarray(u, float)
    A, B = np.array(A0, float), np.array(B0, float)
    n, m = B.shape
    rows = tuple(rows)
    p = len(rows) * (n + m)
    sw = 1.0 / np.asarray(std, float)
    empty = np.full((p, p), np.nan)
    if (y.ndim != 2 or y.shape[1] != n + len(derivative_rows) or u.shape != (len(y), m)
            or len(y) < 4 * (p + n) or sw.shape != (y.shape[1],)):
        return OutputErrorFit(A, B, np.zeros(n), math.inf, math.inf, 0, empty, len(y),
                              "data too short or of the wrong shape for the fit")
    # A NaN reading is one not taken (a channel read at a lower rate than the others):
    # weight 0. Anything else not finite is bad data.
    taken = ~np.isnan(y)
    if not (np.all(np.isfinite(y[taken])) and np.all(np.isfinite(u))
            and np.all(np.isfinite(sw)) and np.all(taken.sum(axis=0) >= 2)):
        return OutputErrorFit(A, B, np.zeros(n), math.inf, math.inf, 0, empty, len(y),
                              "non-finite data, or a channel never read")
    W = np.where(taken, sw[None, :], 0.0)
    y = np.where(taken, y, 0.0)
    x0 = np.array([y[taken[:, i], i][0] for i in range(n)])

    def cost_of(A_, B_, x0_):
        x_ = simulate(A_, B_, x0_, u, h)
        r_ = (y - outputs(A_, B_, x_, u, derivative_rows)) * W
        c_ = float(np.sum(r_ * r_))
        return (c_ if math.isfinite(c_) else math.inf), x_, r_

    cost, x, r = cost_of(A, B, x0)
    cost_start = cost
    lam = 1e-3
    it = 0
    JtJ = None
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is reported
        S, F = _sensitivities(A, x, u, rows, h)
        Jd = np.einsum("ab,kbj->kaj", A, S)[:, list(derivative_rows)] + F[:, list(derivative_rows)]
        J = np.concatenate([S, Jd], axis=1) * W[:, :, None]
        Jf = J.reshape(-1, p + n)
        JtJ = Jf.T @ Jf
        Jtr = Jf.T @ r.reshape(-1)
        D = np.diag(np.diag(JtJ)) + 1e-300 * np.eye(p + n)
        accepted = False
        while lam < 1e10:
            try:
                step = np.linalg.solve(JtJ + lam * D, Jtr)
            except np.linalg.LinAlgError:
                lam *= 10
                continue
            M = np.hstack([A, B])
            M[list(rows)] += step[:p].reshape(len(rows), n + m)
            cn, xn, rn = cost_of(M[:, :n], M[:, n:], x0 + step[p:])
            if cn < cost:
                A, B, x0 = M[:, :n], M[:, n:], x0 + step[p:]
                improvement, cost, x, r = cost - cn, cn, xn, rn
                lam = max(lam / 3, 1e-12)
                accepted = True
                break
            lam *= 10
        if not accepted or improvement <= rel_tol * cost:
            break
    reason = ""
    if not accepted and it == 1:
        reason = "output error: no step lowered the cost"
    try:
        cov = np.linalg.inv(JtJ)[:p, :p] if JtJ is not None else empty
    except np.linalg.LinAlgError:
        cov, reason = empty, reason or "output error: the data do not determine the model"
    if it >= max_iter and accepted and improvement > 1e3 * rel_tol * cost:
        reason = reason or f"output error: not converged in {max_iter} iterations"
    return OutputErrorFit(A, B, x0, cost_start, cost, it, 0.5 * (cov + cov.T), len(y), reason)
