"""Algorithm 1: model-free policy iteration on eq. (26), corrected, column-scaled, factored once.

Along any trajectory of ``z' = A z + B v`` (the learning input ``v = -K0 z + e`` included), the
Kleinman pair ``(P_i, K_{i+1} = R^-1 B^T P_i)`` satisfies, over each interval (the paper's
eq. (24) with its left side reversed and ``x`` written for ``z``, ``docs/theory/irl.md`` section 1):

    z(t+dT)^T P_i z(t+dT) - z(t)^T P_i z(t)
        = -int z^T (Q + K_i^T R K_i) z + 2 int (v + K_i z)^T R K_{i+1} z.

Stacked over ``N`` intervals this is eq. (26), ``Psi_i [p_i; vec K_{i+1}] = Phi_i`` with
``Psi_i = [delta_zz, -2 I_zz (I_{n+p} (x) K_i^T R) - 2 I_zv (I_{n+p} (x) R)]`` (the paper's
``I_n`` must be ``I_{n+p}``) and ``Phi_i = -I_zz vec(Q_i)``.

Operator solve (``docs/theory/irl.md`` section 5). ``Psi_i``'s columns are ``delta_zz`` and linear
maps of ``Theta = [I_zz, I_zv]`` (distinct columns, ``q + m n_z`` of them). ``Theta`` is
column-scaled and QR-factored once; ``X = Theta^+ delta_zz`` (``q`` right-hand sides) is
computed once. Writing ``W = R K_{i+1}`` and ``X = [X_zz; X_zv]``, eq. (26) becomes

    (X_zz - T_i X_zv) p_i = -ptilde(Q_i),      vec W = X_zv p_i / 2,

with ``T_i w = ptilde(K_i^T W)``: one ``q x q`` solve per iteration and no normal equations
(they would square the condition number). ``p = ptilde(P) = [P_aa, 2 P_ab (a < b)]``. When
``delta_zz`` lies in the range of ``Theta`` (exact data) this is the exact solution of eq. (26);
otherwise it is the least-squares fit of ``delta_zz`` composed with the exact Kleinman step.

Stopping rule: ``||P_i - P_{i-1}||_F <= tol ||P_i||_F`` (the paper's ``||P~_{i+1} - P~_i|| <=
epsilon``), at most ``max_iter`` evaluations. Every result is checked (:mod:`.checks`).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.linalg.lapack import dgeqp3, dgesv, dgetrf, dgetrs, dormqr, dtrcon, dtrtrs

from . import checks
from .accumulator import IrlData
from .results import LearningResult


def _reject(code: str, reason: str, **kw) -> LearningResult:
    base = dict(K=None, P=None, iterations=0, converged=False)
    base.update(kw)
    return LearningResult(accepted=False, reason=reason, reason_code=code, **base)


class FactoredData:
    """``Theta = [I_zz, I_zv]`` column-scaled and QR-factored once, with ``X = Theta^+ dzz``.

    Attributes: ``rank`` (numerical, from the column-pivoted QR of the scaled ``Theta``),
    ``n_unknowns`` (``q + m n_z``), ``condition_number`` (1-norm estimate of the scaled
    ``Theta``; ``inf`` when rank deficient), ``X_zz`` (q x q), ``X_zv`` (m n_z x q).
    LAPACK is called directly (dgeqp3, dormqr, dtrtrs, dtrcon): the Python wrappers cost more
    than the arithmetic at Algorithm 1's size.
    """

    def __init__(self, data: IrlData, rank_rtol: float = 1e-10):
        self.data = data
        n_z, m = data.n_z, data.m
        self.q = q = n_z * (n_z + 1) // 2
        self.n_unknowns = c = q + m * n_z
        self.X_zz = self.X_zv = None
        self.rank = 0
        self.condition_number = float("inf")
        theta = np.hstack([data.I_zz_distinct, data.I_zv])
        scale = np.sqrt(np.einsum("ij,ij->j", theta, theta))
        scale[scale == 0] = 1.0  # an all-zero column shows up as a zero pivot below
        qr, jpvt, tau, _, info = dgeqp3(theta / scale)
        if info != 0:
            return
        diag = np.abs(np.diagonal(qr))
        self.rank = int(np.sum(diag > rank_rtol * diag[0])) if diag[0] > 0 else 0
        if self.rank < c:
            return
        r = qr[:c]  # dtrcon and dtrtrs read only the upper triangle (R)
        rcond, _ = dtrcon(r, norm="1", uplo="U")
        if rcond > 0:
            self.condition_number = float(1.0 / rcond)
        qtb, _, info = dormqr("L", "T", qr, tau, data.delta_zz, lwork=64 * max(q, 1))
        y_piv, info2 = dtrtrs(r, qtb[:c])
        if info or info2:
            self.rank = 0
            return
        # Theta S[:, piv] = Q R with S = diag(1/scale); X = S Y, Y[piv] = y_piv.
        y = np.empty((c, q))
        y[jpvt - 1] = y_piv
        X = y / scale[:, None]
        self.X_zz, self.X_zv = X[:q], X[q:]


@functools.lru_cache(maxsize=8)
def _layout(n: int, m: int):
    """Index tables for the symmetric and Kronecker bookkeeping of size ``n`` (and ``m`` inputs).

    ``pt_a, pt_b, pt_w``: ``ptilde(M) = (M.flat[pt_a] + M.flat[pt_b]) * pt_w``;
    ``un_idx, un_w``: ``P.flat = p[un_idx] * un_w``; ``t_a, t_b``: gather indices into
    ``[K.flat, 0]`` building ``T`` of :func:`_t_matrix`.
    """
    iu0, iu1 = np.triu_indices(n)
    q = iu0.size
    diag = iu0 == iu1
    pt_a, pt_b = iu0 * n + iu1, iu1 * n + iu0
    pt_w = np.where(diag, 0.5, 1.0)
    pair = np.empty((n, n), int)
    pair[iu0, iu1] = np.arange(q)
    pair[iu1, iu0] = np.arange(q)
    un_idx = pair.ravel()
    un_w = np.where(np.eye(n, dtype=bool), 1.0, 0.5).ravel()
    # T[r, c*n + d] = K[c, a] [d == b] + K[c, b] [d == a] (a < b), K[c, a] [d == a] (a == b)
    zero = m * n
    t_a = np.full((q, m, n), zero)
    t_b = np.full((q, m, n), zero)
    r = np.arange(q)
    for c in range(m):
        t_a[r, c, iu1] = c * n + iu0
        t_b[r[~diag], c, iu0[~diag]] = c * n + iu1[~diag]
    frob_w = np.where(diag, 1.0, 0.5)
    pt_mat = np.zeros((q, n * n))  # ptilde(M) = pt_mat @ M.ravel()
    pt_mat[r, pt_a] += pt_w
    pt_mat[r, pt_b] += pt_w
    return (pt_a, pt_b, pt_w, un_idx, un_w, t_a.reshape(q, -1), t_b.reshape(q, -1), frob_w,
            pt_mat)


def ptilde(M: np.ndarray) -> np.ndarray:
    """``[M_aa, M_ab + M_ba (a < b)]``: ``z^T M z = zhat . ptilde(M)`` (upper-triangle order)."""
    pt_a, pt_b, pt_w = _layout(M.shape[-1], 1)[:3]
    flat = M.reshape(*M.shape[:-2], -1)
    return (flat[..., pt_a] + flat[..., pt_b]) * pt_w


def unptilde(p: np.ndarray, n: int) -> np.ndarray:
    """The symmetric ``P`` with ``ptilde(P) = p``."""
    lay = _layout(n, 1)
    return (p[lay[3]] * lay[4]).reshape(n, n)


def _t_matrix(K: np.ndarray) -> np.ndarray:
    """``T`` (q x m n_z) with ``T vec(W) = ptilde(K^T W)`` for ``W`` (m x n_z), row-major vec."""
    m, n = K.shape
    t_a, t_b = _layout(n, m)[5:7]
    k_pad = np.append(K.ravel(), 0.0)
    return k_pad[t_a] + k_pad[t_b]


class _PolicyEvaluator:
    """Solves ``(X_zz - T_i X_zv) p = rhs`` for successive ``K_i`` (the reduced eq. (26)).

    ``M_i = A_0 - (T_i - T_0) X_zv`` with ``A_0 = M_0`` LU-factored once; the update has rank
    at most ``m n_z`` (38 for Algorithm 2 against ``q = 190``), so each later solve uses the
    Woodbury identity ``M_i^-1 = A_0^-1 + A_0^-1 U (I - V A_0^-1 U)^-1 V A_0^-1`` with
    ``U = T_i - T_0``, ``V = X_zv``: two LU solves and an ``m n_z`` system per iteration.
    For small ``q`` (Algorithm 1: 28) ``M_i`` is formed and solved directly instead.
    """

    #: below this many unknowns a fresh LU per iteration is cheaper than the Woodbury update
    DIRECT_MAX_Q = 64

    def __init__(self, fd: FactoredData, K0: np.ndarray):
        self.V = fd.X_zv
        self.X_zz = fd.X_zz
        self.direct = fd.q <= self.DIRECT_MAX_Q
        m, n = K0.shape
        self.t_a, self.t_b = _layout(n, m)[5:7]
        self.k_pad = np.zeros(m * n + 1)
        self.T0 = self._t(K0)
        self.lu, self.piv, info = dgetrf(fd.X_zz - self.T0 @ self.V)
        if info != 0:
            raise np.linalg.LinAlgError("the first policy evaluation is singular")
        zt, info = dgetrs(self.lu, self.piv, self.V.T, trans=1)  # (V A_0^-1)^T
        self.Z = zt.T
        self.eye = np.eye(self.V.shape[0])

    def first(self, rhs: np.ndarray) -> np.ndarray:
        """The solve for ``K_0`` itself."""
        return dgetrs(self.lu, self.piv, rhs)[0]

    def _t(self, K: np.ndarray) -> np.ndarray:
        self.k_pad[:-1] = K.ravel()
        return self.k_pad[self.t_a] + self.k_pad[self.t_b]

    def solve(self, K: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        if self.direct:
            _, _, x, info = dgesv(self.X_zz - self._t(K) @ self.V, rhs)
            if info != 0:
                raise np.linalg.LinAlgError("singular policy evaluation")
            return x
        y = dgetrs(self.lu, self.piv, rhs)[0]
        U = self._t(K) - self.T0
        s, info = dgesv(self.eye - self.Z @ U, self.V @ y)[2:]
        if info != 0:
            raise np.linalg.LinAlgError("singular policy evaluation")
        return y + dgetrs(self.lu, self.piv, U @ s)[0]


def solve_policy_iteration(data: IrlData, Q, R, K0, *, n_integral: int = 1, tol: float = 1e-10,
                           max_iter: int = 30, rank_rtol: float = 1e-10,
                           psd_rtol: float = 1e-3,
                           factored: FactoredData | None = None) -> LearningResult:
    """Model-free policy iteration on eq. (26) from the data of one learning window.

    Parameters
    ----------
    data : :class:`IrlData` from the accumulator (``z`` of dimension ``n_z``, ``v`` of ``m``).
    Q, R : cost weights of ``J = int z^T Q z + v^T R v`` (``Q`` PSD, ``R`` PD).
    K0 : the gain applied while the data were taken (must stabilize; ``K0 = 0`` never does).
    n_integral : trailing entries of ``z`` that are tracking errors (their ``K0`` columns are
        the integral gain).
    tol, max_iter : stopping rule ``||P_i - P_{i-1}||_F <= tol ||P_i||_F``.
    rank_rtol : pivots of the scaled data below this fraction of the largest count as zero.
    psd_rtol : the final ``P`` is rejected when an eigenvalue is below ``-psd_rtol`` times the
        largest. Algorithm 2's ``P_bar = M_bar^T P M_bar`` is singular (rank 7 of 19) and its
        null-space eigenvalues are estimation noise of either sign, hence the tolerance. The
        same test on ``P_0`` detects a ``K0`` that the data show is not stabilizing (Lyapunov:
        for a Hurwitz ``A - B K0`` and ``Q_0 >= 0`` the solution is semidefinite; for an
        unstable one it is clearly indefinite).
    factored : a :class:`FactoredData` of ``data`` to reuse (repeated solves, benchmarks).

    Returns a :class:`LearningResult`; ``accepted`` only when every check passed. ``P_0`` is
    checked (a non-PSD ``P_0`` means the data show ``K0`` is not stabilizing) and so is the
    final ``P``; the iterates in between are kept in the history.
    """
    n_z, m = data.n_z, data.m
    Q = np.asarray(Q, float)
    R = np.asarray(R, float)
    problem = checks.k0_problem(K0, n_z, m, n_integral)
    if problem:
        code = checks.NON_FINITE if "not finite" in problem else checks.K0_NOT_ADMISSIBLE
        return _reject(code, problem)
    q = n_z * (n_z + 1) // 2
    n_unknowns = q + m * n_z
    problem = checks.data_problem((data.delta_zz, data.I_zz_distinct, data.I_zv))
    if problem:
        return _reject(checks.NON_FINITE, problem, n_unknowns=n_unknowns,
                       n_intervals=data.n_intervals)
    if data.n_intervals < n_unknowns:
        return _reject(checks.NOT_ENOUGH_DATA,
                       f"{data.n_intervals} data intervals for {n_unknowns} unknowns",
                       n_unknowns=n_unknowns, n_intervals=data.n_intervals)
    fd = factored if factored is not None else FactoredData(data, rank_rtol)
    info = dict(rank=fd.rank, n_unknowns=n_unknowns, condition_number=fd.condition_number,
                n_intervals=data.n_intervals)
    if fd.rank < n_unknowns:
        return _reject(checks.RANK_DEFICIENT,
                       f"data rank {fd.rank} of {n_unknowns}: excitation too poor "
                       "(independent signals on every input are needed)", **info)
    R_inv = np.linalg.inv(R)
    K = np.asarray(K0, float)
    Ks, ps = [K], []
    try:
        evaluator = _PolicyEvaluator(fd, K)
    except np.linalg.LinAlgError as exc:
        return _reject(checks.K0_NOT_STABILIZING, f"the data show K0 is not stabilizing ({exc})",
                       **info)
    # vec K_{i+1} = R^-1 W = k_map p_i with vec W = X_zv p / 2 (row-major vec).
    k_map = 0.5 * (R_inv[:, None, :, None] * np.eye(n_z)[None, :, None, :]).reshape(
        m * n_z, m * n_z) @ fd.X_zv  # (R^-1 kron I) X_zv / 2
    pt_q = ptilde(Q)
    wf, pt_mat = _layout(n_z, 1)[7:9]
    converged = False
    # The loop is lean on purpose: at Algorithm 1's size each numpy call costs about as much
    # as the arithmetic, so checks run on scalar sums and the history is built at the end.
    for it in range(1, max_iter + 1):
        rhs = -(pt_q + pt_mat @ (K.T @ (R @ K)).ravel())
        try:
            p = evaluator.solve(K, rhs) if it > 1 else evaluator.first(rhs)
        except np.linalg.LinAlgError:
            return _reject(checks.NOT_CONVERGED, f"policy evaluation {it} is singular",
                           iterations=it - 1, K=K, K_history=tuple(Ks),
                           P_history=tuple(unptilde(x, n_z) for x in ps), **info)
        K_prev, K = K, (k_map @ p).reshape(m, n_z)
        ps.append(p)
        Ks.append(K)
        if not math.isfinite(p.sum()):
            Ps = [unptilde(x, n_z) for x in ps]
            return _reject(checks.NON_FINITE, f"iterate {it} is not finite", K=K, P=Ps[-1],
                           iterations=it, K_history=tuple(Ks), P_history=tuple(Ps), **info)
        if it == 1:
            problem = checks.psd_problem(unptilde(p, n_z), psd_rtol)
            if problem:
                return _reject(checks.K0_NOT_STABILIZING,
                               f"the data show K0 is not stabilizing: P_0 {problem[2:]}",
                               K=K, P=unptilde(p, n_z), iterations=1, K_history=tuple(Ks),
                               P_history=(unptilde(p, n_z),), **info)
        else:
            d = p - ps[-2]
            if (d * d) @ wf <= tol * tol * ((p * p) @ wf):  # ||P_i - P_{i-1}||_F <= tol ||P_i||_F
                converged = True
                break
    w = fd.X_zv @ ps[-1] * 0.5
    lay = _layout(n_z, 1)
    Ps = list((np.array(ps)[:, lay[3]] * lay[4]).reshape(-1, n_z, n_z))
    residual = _residual(data, ps[-1], w, K_prev, rhs, n_z)
    hist = dict(K_history=tuple(Ks), P_history=tuple(Ps), iterations=len(Ps))
    if not converged:
        change = _p_change(ps[-1], ps[-2], n_z) if len(ps) > 1 else 1.0
        return _reject(checks.NOT_CONVERGED,
                       f"no convergence in {max_iter} iterations (last relative change "
                       f"{change:.3g})", K=K, P=Ps[-1], residual=residual, **hist, **info)
    problem = checks.psd_problem(Ps[-1], psd_rtol)
    if problem:
        return _reject(checks.P_NOT_PSD, f"final {problem}", K=K, P=Ps[-1],
                       residual=residual, **hist, **info)
    return LearningResult(accepted=True, reason=None, reason_code="", K=K, P=Ps[-1],
                          converged=True, residual=residual, **hist, **info)


def _p_change(p_new: np.ndarray, p_old: np.ndarray, n: int) -> float:
    """``||P_new - P_old||_F / ||P_new||_F`` computed on the ``ptilde`` vectors."""
    wf = _layout(n, 1)[7]  # Frobenius weights: 1 on the diagonal, 1/2 off it (p = 2 P_ab)
    d = p_new - p_old
    return math.sqrt(float((d * d) @ wf) / max(float((p_new * p_new) @ wf), 1e-300))



def _residual(data: IrlData, p, w, K_i, rhs, n_z) -> float:
    """``||Psi_i x - Phi_i|| / ||Phi_i||`` of eq. (26), last solve; ``rhs = -ptilde(Q_i)``."""
    phi = data.I_zz_distinct @ rhs
    psi_x = (data.delta_zz @ p - data.I_zv @ (2.0 * w)
             - data.I_zz_distinct @ (2.0 * ptilde(K_i.T @ w.reshape(-1, n_z))))
    return float(np.linalg.norm(psi_x - phi) / max(np.linalg.norm(phi), 1e-300))


def learn_state_feedback(data: IrlData, Q, R, K0, **options) -> LearningResult:
    """Algorithm 1 (full-state feedback): :func:`solve_policy_iteration` on ``z = [x_p'; e]``.

    ``options`` are those of :func:`solve_policy_iteration` (``tol``, ``max_iter``, ...).
    """
    return solve_policy_iteration(data, Q, R, K0, **options)
