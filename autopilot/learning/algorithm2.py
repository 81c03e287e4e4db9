"""Algorithm 2: output-feedback IRL through the state parameterization of Lemma 2.

Filters (seed paper eq. (10), Rizvi & Lin): for each input and output channel
``zeta' = Af zeta + b s`` with ``(Af, b)`` controllable and characteristic polynomial
``(s - pole)^n`` (observer poles at -5 by default). Then (eq. (9), (32))
``x_p = M_u zeta_u + M_y zeta_y + eps`` where ``eps' = (A_p - L C_p) eps`` decays with the
observer poles, like ``(5t)^5 exp(-5t)``: it is not the "small constant" of the paper's text
after eq. (32), so the first seconds of data must be discarded (at least 7.5 s from a cold
filter start, ``docs/theory/irl.md`` section 3) or the filters started at their steady state.

Learning runs Algorithm 1's solver on ``z_bar = [zeta_u'; zeta_y'; e]`` (eq. (33);
``m n + p n + p = 19`` entries), where ``zeta' = Af zeta + b s`` comes from the filter states
(no differentiation). The unknowns are ``P_bar = M_bar^T P M_bar`` (19 x 19, rank 7, 190
distinct entries) and ``K_bar = K M_bar`` (2 x 19): 228 in all (eqs. (35)-(37)), with
``M_bar = [[M_u, M_y, 0], [0, 0, I_p]]``. The learned law ``v = -K_bar z_bar`` (36) is a dynamic
output-feedback PI controller that needs only ``y`` (V) and the actuator signals.

Costs. A cost on measured signals (:func:`measured_cost`, the default: weights on ``e`` and
optionally on ``zeta_y'``) is model-free. The paper's ``Q_bar = M_bar^T Q M_bar``
(:func:`model_cost`) and ``K_bar0 = K0 M_bar`` need ``M_u, M_y``, hence the model; so does the
comparison with the model-based answer. :func:`parameterization_matrices` computes them from a
model for that comparison and for the estimated-state display (the paper's Fig. 16).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .accumulator import IrlData
from .algorithm1 import solve_policy_iteration
from .results import LearningResult

DEFAULT_OBSERVER_POLE_RAD_S = -5.0


def filter_realization(n: int, pole_rad_s: float = DEFAULT_OBSERVER_POLE_RAD_S,
                       realization: str = "scaled_companion") -> tuple[np.ndarray, np.ndarray]:
    """``(Af, b)`` with characteristic polynomial ``(s - pole)^n``.

    ``"scaled_companion"`` (default): the paper's companion form (``b = [0 ... 0 1]^T``,
    states ``s^(k-1) / (s + lam)^n`` of the input, ``lam = -pole``) under the diagonal
    similarity ``zeta~_k = lam^(n-k+1) zeta_k``, so that every entry of ``Af`` and ``b`` is
    O(lam) instead of up to 18750 (n = 6, pole -5) while the basis stays the same
    (column scaling of the data makes diagonal state scaling irrelevant to the solve).
    ``"companion"``: the paper's form as printed. ``"chain"``: ``n`` cascaded lags
    ``lam / (s + lam)``; well scaled but its states are nearly collinear below ``lam`` (all
    close to the input), which on the VFA makes the 228-column data about 1e4 times worse
    conditioned (cond ~1e12 against ~3e8): kept for comparison only.
    """
    lam = -float(pole_rad_s)
    if lam <= 0:
        raise ValueError(f"observer pole must be negative, got {pole_rad_s}")
    if realization == "chain":
        Af = lam * (np.eye(n, k=-1) - np.eye(n))
        b = np.zeros(n)
        b[0] = lam
    elif realization == "scaled_companion":
        # companion form under zeta~_k = lam^(n-k+1) zeta_k: entries O(lam) instead of lam^n
        coeffs = np.poly(np.full(n, -lam))
        d = lam ** np.arange(n, 0, -1.0)
        Ac = np.eye(n, k=1)
        Ac[-1] = -coeffs[1:][::-1]
        Af = (d[:, None] * Ac) / d[None, :]
        b = np.zeros(n)
        b[-1] = d[-1]
    elif realization == "companion":
        coeffs = np.poly(np.full(n, -lam))  # s^n + c1 s^(n-1) + ... + cn
        Af = np.eye(n, k=1)
        Af[-1] = -coeffs[1:][::-1]
        b = np.zeros(n)
        b[-1] = 1.0
    else:
        raise ValueError(f"unknown realization {realization!r}; use 'chain' or 'companion'")
    return Af, b


class ParameterizationFilters:
    """The filter bank of eq. (10) run online, one step per control sample.

    ``zeta_u`` (m, n) and ``zeta_y`` (p, n) are advanced exactly for inputs linear over the
    step (first-order hold). :meth:`reset` starts them at their steady state for the given
    ``u`` and ``y`` (model-free; no parameterization transient) or at zero (the paper).
    """

    def __init__(self, n: int, m: int, p: int, pole_rad_s: float = DEFAULT_OBSERVER_POLE_RAD_S,
                 realization: str = "scaled_companion"):
        self.n, self.m, self.p = n, m, p
        self.Af, self.b = filter_realization(n, pole_rad_s, realization)
        self.zeta_u = np.zeros((m, n))
        self.zeta_y = np.zeros((p, n))
        self._u = np.zeros(m)
        self._y = np.zeros(p)
        self._steady = -np.linalg.solve(self.Af, self.b)  # zeta_ss per unit input
        self._cache: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    @property
    def n_z_bar(self) -> int:
        return self.m * self.n + self.p * self.n + self.p

    def reset(self, u, y, steady: bool = True) -> None:
        """Start at the steady state for constant ``u``, ``y`` (or at zero)."""
        self._u = np.array(u, float).reshape(self.m)
        self._y = np.array(y, float).reshape(self.p)
        if steady:
            self.zeta_u = np.outer(self._u, self._steady)
            self.zeta_y = np.outer(self._y, self._steady)
        else:
            self.zeta_u = np.zeros((self.m, self.n))
            self.zeta_y = np.zeros((self.p, self.n))

    def _discrete(self, dt: float):
        if dt in self._cache:
            return self._cache[dt]
        if len(self._cache) > 8:
            self._cache.clear()
        self._cache[dt] = foh_discretization(self.Af, self.b, dt)
        return self._cache[dt]

    def step(self, u, y, dt: float) -> None:
        """Advance by ``dt`` to the new samples ``u``, ``y`` (linear in between)."""
        phi, g0, g1 = self._discrete(float(dt))
        u = np.asarray(u, float).reshape(self.m)
        y = np.asarray(y, float).reshape(self.p)
        self.zeta_u = self.zeta_u @ phi.T + np.outer(self._u, g0) + np.outer(u - self._u, g1)
        self.zeta_y = self.zeta_y @ phi.T + np.outer(self._y, g0) + np.outer(y - self._y, g1)
        self._u, self._y = u, y

    def z_bar(self, error) -> np.ndarray:
        """``[zeta_u'; zeta_y'; e]`` (eq. (33)) now, with ``zeta' = Af zeta + b s``."""
        du = self.zeta_u @ self.Af.T + np.outer(self._u, self.b)
        dy = self.zeta_y @ self.Af.T + np.outer(self._y, self.b)
        return np.concatenate([du.ravel(), dy.ravel(), np.atleast_1d(np.asarray(error, float))])


class RateDrivenFilters:
    """The filters of eq. (10) run on the signal RATES: their states are ``w = zeta'``.

    Differentiating ``zeta' = Af zeta + b s`` gives ``w' = Af w + b s'``, so the ``zeta'``
    entries of ``z_bar`` (eq. (33)) are the states of the same filter driven by ``u'``
    (the actuator rates) and ``y'`` (V' from the sensors). Started at ``w = 0`` (signals at
    rest), ``w`` equals the ``zeta'`` of :class:`ParameterizationFilters` on deviations.

    Why: ``Af zeta + b y`` cancels to about the size of ``y'`` / ``lam`` for slow signals, so
    it loses the digits of ``y`` (V = 68 ft/s, deviations of 1e-7 under the small excitation
    the nonlinear plant needs); the rates are measured near zero at full relative precision.
    On the nonlinear VFA through the autopilot's sampled loop this took Algorithm 2 from
    rejected (P_0 indefinite) to an accepted gain (measured, ``tests/unit/autopilot``).

    The ``m + p`` channels are one ``(m + p, n)`` state advanced together (exact for inputs
    linear over each step, like :class:`ParameterizationFilters`): it runs at every
    physics sub-sample of the control loop.
    """

    def __init__(self, n: int, m: int, p: int, pole_rad_s: float = DEFAULT_OBSERVER_POLE_RAD_S,
                 realization: str = "scaled_companion"):
        self.n, self.m, self.p = n, m, p
        self.Af, self.b = filter_realization(n, pole_rad_s, realization)
        self.W = np.zeros((m + p, n))
        self._s = np.zeros(m + p)
        self._cache: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    @property
    def n_z_bar(self) -> int:
        return (self.m + self.p) * self.n + self.p

    def reset(self) -> None:
        """Signals at rest: ``w = zeta' = 0``."""
        self.W[:] = 0.0
        self._s[:] = 0.0

    def start_step(self, u_rate) -> None:
        """Hold ``u' = u_rate`` over the step that follows (a ramped actuator)."""
        self._s[:self.m] = u_rate

    def _discrete(self, dt: float):
        d = self._cache.get(dt)
        if d is None:
            phi, g0, g1 = foh_discretization(self.Af, self.b, dt)
            d = self._cache[dt] = (phi.T.copy(), g0, g1)
            if len(self._cache) > 8:
                self._cache = {dt: d}
        return d

    def step(self, u_rate, y_rate, dt: float) -> None:
        """Advance by ``dt`` to the new rates (linear in between)."""
        phi_t, g0, g1 = self._discrete(float(dt))
        s_new = np.empty(self.m + self.p)
        s_new[:self.m] = u_rate
        s_new[self.m:] = y_rate
        self.W = self.W @ phi_t + np.outer(self._s, g0) + np.outer(s_new - self._s, g1)
        self._s = s_new

    def z_bar(self, error) -> np.ndarray:
        """``[zeta_u'; zeta_y'; e]`` (eq. (33)) from the filter states."""
        out = np.empty(self.n_z_bar)
        out[:-self.p] = self.W.ravel()
        out[-self.p:] = error
        return out


def foh_discretization(Af, b, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Phi, g0, g1)`` with ``zeta(t + dt) = Phi zeta(t) + g0 s(t) + g1 (s(t + dt) - s(t))``
    for ``zeta' = Af zeta + b s`` and ``s`` linear over the step (one matrix exponential)."""
    n = Af.shape[0]
    big = np.zeros((n + 2, n + 2))
    big[:n, :n] = Af
    big[:n, n] = b
    big[n, n + 1] = 1.0 / dt
    e = sla.expm(big * dt)
    return e[:n, :n], e[:n, n], e[:n, n + 1]


@dataclass(frozen=True)
class Parameterization:
    """``M_u`` (n x m n), ``M_y`` (n x p n), ``M_bar`` ((n+p) x (m n + p n + p)) and ``L``."""

    M_u: np.ndarray
    M_y: np.ndarray
    M_bar: np.ndarray
    L: np.ndarray

    def estimate_state(self, zeta_u, zeta_y) -> np.ndarray:
        """``x_bar = M_u zeta_u + M_y zeta_y`` (eq. (32)), e.g. the estimated V of Fig. 16."""
        return self.M_u @ np.ravel(zeta_u) + self.M_y @ np.ravel(zeta_y)


def parameterization_matrices(A_p, B_p, C_p, Af, b) -> Parameterization:
    """``M_u``, ``M_y`` of Lemma 2 from a model (single output).

    With ``L`` placing the observer ``A_o = A_p - L C_p`` at the filter's characteristic
    polynomial (Ackermann), ``x' = A_o x + B_p u + L y``; for a filter ``zeta' = Af zeta + b s``
    the map ``M = ctrb(A_o, g) ctrb(Af, b)^-1`` satisfies ``M Af = A_o M`` (Cayley-Hamilton) and
    ``M b = g``, so ``x - sum M_i zeta_i`` obeys ``eps' = A_o eps``.
    """
    A_p = np.asarray(A_p, float)
    B_p = np.asarray(B_p, float)
    C_p = np.atleast_2d(np.asarray(C_p, float))
    n, m, p = A_p.shape[0], B_p.shape[1], C_p.shape[0]
    if p != 1:
        raise ValueError("parameterization_matrices handles one output (the velocity hold)")
    coeffs = np.poly(Af)  # characteristic polynomial of the filter
    phi = sum(c * np.linalg.matrix_power(A_p, n - k) for k, c in enumerate(coeffs))
    obs = np.vstack([C_p @ np.linalg.matrix_power(A_p, k) for k in range(n)])
    e_n = np.zeros(n)
    e_n[-1] = 1.0
    L = phi @ np.linalg.solve(obs, e_n)
    A_o = A_p - np.outer(L, C_p[0])
    cf_inv = np.linalg.inv(_ctrb(Af, b))
    M_u = np.hstack([_ctrb(A_o, B_p[:, i]) @ cf_inv for i in range(m)])
    M_y = _ctrb(A_o, L) @ cf_inv
    M_bar = np.zeros((n + p, m * n + p * n + p))
    M_bar[:n, : m * n] = M_u
    M_bar[:n, m * n: (m + p) * n] = M_y
    M_bar[n:, (m + p) * n:] = np.eye(p)
    return Parameterization(M_u=M_u, M_y=M_y, M_bar=M_bar, L=L)


def _ctrb(A, g) -> np.ndarray:
    cols = [np.asarray(g, float)]
    for _ in range(A.shape[0] - 1):
        cols.append(A @ cols[-1])
    return np.column_stack(cols)


def measured_cost(n: int, m: int, p: int, error_weight: float = 1.0,
                  output_rate_weight: float = 0.0) -> np.ndarray:
    """Model-free ``Q_bar`` on measured signals: ``error_weight`` on ``e`` and
    ``output_rate_weight`` on each filtered output rate ``zeta_y'`` entry.

    A weight on ``e`` alone equals the paper's ``M_bar^T Q M_bar`` for
    ``Q = diag(0, ..., 0, error_weight)``, because ``e`` is the last entry of both ``z`` and
    ``z_bar``.
    """
    d = np.zeros(m * n + p * n + p)
    d[m * n: (m + p) * n] = output_rate_weight
    d[(m + p) * n:] = error_weight
    return np.diag(d)


def model_cost(Q, M_bar) -> np.ndarray:
    """The paper's ``Q_bar = M_bar^T Q M_bar`` (after eq. (37)); needs the model."""
    return M_bar.T @ np.asarray(Q, float) @ M_bar


def learn_output_feedback(data: IrlData, Q_bar, R, K_bar0, *, n_outputs: int = 1,
                          **options) -> LearningResult:
    """Algorithm 2: policy iteration on eq. (37) over ``z_bar`` data (228 unknowns on the VFA).

    ``data`` comes from an accumulator fed ``(t, z_bar, v)``; ``K_bar0`` must stabilize (an
    integral-only gain, which lives on the ``e`` entry, needs no model). ``options`` as for
    :func:`~autopilot.learning.algorithm1.solve_policy_iteration`.
    """
    return solve_policy_iteration(data, Q_bar, R, K_bar0, n_integral=n_outputs, **options)


def output_feedback_loop(A_p, B_p, C_p, Af, b):
    """``(F0, G0, S)`` of the velocity-form output-feedback loop on a linear model:
    ``w = [x_p'; e; w_u; w_y]`` with ``w' = F0 w + G0 v`` and ``z_bar = S w``.

    The filters run on the rates (``RateDrivenFilters``): ``w_u' = Af w_u + b v`` and
    ``w_y' = Af w_y + b C_p x_p'``, so ``w_u = zeta_u'`` and ``w_y = zeta_y'`` (eq. (33)).
    """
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


def output_feedback_cost(A_p, B_p, C_p, Af, b, K_bar, Q, R, M_bar):
    """Closed-loop cost of ``v = -K_bar z_bar`` on the linear plant from unit-covariance
    ``z_bar(0)`` consistent with the parameterization (``z(0) = M_bar z_bar(0)``); ``inf`` if
    the 25-state loop is unstable. Comparable with ``trace(M_bar^T P* M_bar)``."""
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
