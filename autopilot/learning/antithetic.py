"""Learning on noisy sensors: output error on antithetic windows, as a learning run (pure).

The paper's IRL (Algorithms 1 and 2) needs the state derivatives' integrals to about the
accuracy of its excitation's effect; on real sensors that is out of reach
(``docs/learning/noisy-sensors.md``). This is the alternative the autopilot offers
(``IRL_METHOD`` 1): a run
flies two windows from the same steady flight, the excitation ``+w`` and then, after a quiet
gap, ``-w`` (the same multisine mirrored). :class:`AntitheticRecorder` keeps the raw
readings of both windows at every physics sub-sample the plant publishes (NaN where a
channel was not read at that instant) and the actuators' positions (ramped linearly over
each sensor period, as the plant ramps a command). :func:`solve_antithetic` takes the odd
part of the two windows (``output_error.odd_part``: the nonlinear plant's even-order
response, the trim and the sensors' offsets cancel), estimates each channel's noise from
the data (:func:`noise_std`), fits ``x' = A x + B u`` by output error from the packaged
design model (``output_error.fit_output_error``; the kinematic rows are given), and designs
the LQR-PI gain of the fit (seed paper eqs. (15)-(19)).

Confidence from the data, not from the model: the fit's covariance ``(J^T W J)^-1`` (scaled
up by the residuals' own chi-square when it exceeds one) says how far the data leave
``[A B]`` uncertain. Models are drawn from it; the new gain is applied only when

- the mean of its cost gap over the drawn models (its expected cost gap: what the data
  leave the gain's cost uncertain by) is within ``max_gap``, and
- the gain in use does not cost less on 90 % of the drawn models or more (the data do not
  say the new gain is worse),

else the run is rejected with the reason and the gain in use stays. The mean, not a high
quantile: the gap is dominated by a few directions of ``[A B]`` and its distribution has a
long tail, so a 90th percentile from tens of draws moved by 2x between draw seeds
(measured at 1/10 of typical: 0.006..0.024 from 40 draws, 0.0095 +- 7 % from 1000, mean
0.004, median 0.0017; the gap of the fit against the plant 1.9e-4); a model no draw's gain
stabilizes makes the mean infinite. (The second rule is not "the data say the new gain is
better": from a gain in use that is already optimal, as the factory gain at its own trim,
every learned gain is as good only within the data's uncertainty, and such a rule would
reject about half of the runs that meet the bar.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .augmented import augment, closed_loop_cost, lqr_pi
from .output_error import fit_output_error, odd_part
from .results import LearningResult

DYNAMIC_ROWS = (0, 1, 4, 6)
"""V', alpha', q', eta_dot': the rows of ``[A B]`` the fit finds (the others are the
kinematics theta' = q, eta' = eta_dot and h' = V sin(theta - alpha), known from the model's
structure and given)."""
KINEMATIC_DUPLICATES = {3: 4, 5: 6}
"""A measured theta' is the pitch gyro's q and eta' the panel gyro's eta_dot (the sensors
publish the same reading twice): read as the states q, eta_dot, not as derivatives."""
CONFIDENCE_QUANTILE = 0.9
"""Reported: the 90th percentile of the drawn gaps; the rule "the gain in use is better on
this fraction of the draws" rejects."""
DRAWS = 200
"""Models drawn from the fit's covariance (a Riccati solve each: about 4 s in all here)."""
MIN_STD_FRACTION = 1e-9
"""A channel's noise std is at least this fraction of its readings' rms (ideal sensors
have none; the fit's weights must stay finite)."""
OE_NOT_SUPPORTED = "oe_not_supported"
OE_NOT_BETTER = "oe_not_better"
OE_FIT_FAILED = "oe_fit_failed"


@dataclass(frozen=True)
class AntitheticPlan:
    """The run's timing in sensor periods: ``window_steps`` with ``+w``, ``gap_steps`` quiet,
    ``window_steps`` with ``-w``."""

    window_steps: int
    gap_steps: int

    @property
    def total_steps(self) -> int:
        return 2 * self.window_steps + self.gap_steps

    def sign(self, k: int) -> float:
        """The excitation's sign in period ``k`` of the run (0 in the gap and after)."""
        if 0 <= k < self.window_steps:
            return 1.0
        start = self.window_steps + self.gap_steps
        if start <= k < start + self.window_steps:
            return -1.0
        return 0.0

    def slot(self, k: int) -> tuple[int, int] | None:
        """``(window, index)`` of period ``k`` (window 0 is ``+w``), None in the gap."""
        if 0 <= k < self.window_steps:
            return 0, k
        start = self.window_steps + self.gap_steps
        if start <= k < start + self.window_steps:
            return 1, k - start
        return None


@dataclass(frozen=True)
class AntitheticData:
    """Both windows' readings and inputs and what the fit needs (all in model units).

    ``y_plus``, ``y_minus``: ``(N, n + len(derivative_rows))`` readings (the states, then
    the measured derivatives ``derivative_rows``), NaN where not read; ``u_plus``,
    ``u_minus``: ``(N, m)`` actuator positions; ``h_s`` the sub-sample spacing; ``A0``,
    ``B0``, ``C`` the start model; ``max_gap`` the acceptance bar; ``seed`` for the draws.
    """

    y_plus: np.ndarray
    u_plus: np.ndarray
    y_minus: np.ndarray
    u_minus: np.ndarray
    derivative_rows: tuple[int, ...]
    h_s: float
    A0: np.ndarray
    B0: np.ndarray
    C: np.ndarray
    max_gap: float
    seed: int = 0
    n_missing_steps: int = 0


class AntitheticRecorder:
    """Collects both windows, one sensor period at a time (``add``), in preallocated arrays."""

    def __init__(self, plan: AntitheticPlan, n_sub: int, n_y: int, m: int) -> None:
        self.plan = plan
        self.n_sub = n_sub
        rows = plan.window_steps * n_sub
        self.y = np.full((2, rows, n_y), np.nan)
        self.u = np.full((2, rows, m), np.nan)
        self.filled = np.zeros((2, plan.window_steps), bool)

    def add(self, k: int, y_rows: np.ndarray, u_rows: np.ndarray) -> None:
        """The readings (``(n_sub, n_y)``) and inputs of period ``k`` of the run; periods in
        the gap, out of range or of the wrong size are ignored."""
        where = self.plan.slot(k)
        if where is None or y_rows.shape != (self.n_sub, self.y.shape[2]):
            return
        w, i = where
        sl = slice(i * self.n_sub, (i + 1) * self.n_sub)
        self.y[w, sl] = y_rows
        self.u[w, sl] = u_rows
        self.filled[w, i] = True

    @property
    def n_missing(self) -> int:
        """Periods of either window with no readings (lost samples)."""
        return int((~self.filled).sum())


def sub_sample_rows(x, x_dot_sub, v_sub, missing_derivatives: int,
                    derivative_rows: tuple[int, ...]) -> np.ndarray:
    """The readings of one sensor period at each of its ``n`` sub-samples: ``(n, 7 +
    len(derivative_rows))``.

    ``x``: the 7 states of the ``Sensors`` sample (the last sub-sample); ``x_dot_sub``
    ``(n, 7)`` and ``v_sub`` ``(n,)``: the burst's derivatives and airspeed at every
    sub-sample. V is read at every sub-sample, and so are q and eta_dot where the sensors
    give theta', eta' (:data:`KINEMATIC_DUPLICATES`); the other states only at the last.
    """
    n = len(v_sub)
    rows = np.full((n, len(x) + len(derivative_rows)), np.nan)
    rows[-1, :len(x)] = x
    rows[:, 0] = v_sub
    for d, state in KINEMATIC_DUPLICATES.items():
        if not missing_derivatives >> d & 1:
            rows[:, state] = x_dot_sub[:, d]
    for j, i in enumerate(derivative_rows):
        rows[:, len(x) + j] = x_dot_sub[:, i]
    return rows


def measured_derivative_rows(missing_derivatives: int, n: int = 7) -> tuple[int, ...]:
    """The derivatives the sensors give of their own (not the kinematic duplicates)."""
    return tuple(i for i in range(n)
                 if not missing_derivatives >> i & 1 and i not in KINEMATIC_DUPLICATES)


def noise_std(y: np.ndarray) -> np.ndarray:
    """Each column's white-noise std from its own readings: the rms of the third
    differences of consecutive readings over sqrt(20) (white noise of std s gives third
    differences of variance C(6, 3) s^2 = 20 s^2; a signal of frequency w sampled every h
    is scaled by (w h)^3: 1e-6 at 9 rad/s and 10 ms). NaN entries (not read) are skipped;
    at least :data:`MIN_STD_FRACTION` of the rms."""
    out = np.empty(y.shape[1])
    for c in range(y.shape[1]):
        col = y[:, c]
        col = col[np.isfinite(col)]
        rms = float(np.sqrt(np.mean(col * col))) if len(col) else 0.0
        d3 = np.diff(col, 3) if len(col) >= 4 else np.zeros(1)
        s = float(np.sqrt(np.mean(d3 * d3) / 20.0))
        out[c] = max(s, MIN_STD_FRACTION * rms, 1e-300)
    return out


@dataclass(frozen=True)
class ConfidenceOfFit:
    """What the draws from the fit's covariance say about the new gain."""

    expected_gap: float
    """The mean of the new gain's cost gap over the draws (inf if any draw is unstable)."""
    gap_quantile: float
    """The :data:`CONFIDENCE_QUANTILE` quantile of the new gain's cost gap over the draws."""
    better_fraction: float
    """Fraction of the draws on which the new gain costs less than the gain in use."""
    draws: int
    gaps: tuple[float, ...] = field(default=(), repr=False)


def draw_models(A, B, L: np.ndarray, rows, draws: int, seed: int):
    """``draws`` models ``[A B]`` moved on ``rows`` by ``L z`` (``z`` standard normal,
    seeded; ``L L^T`` the covariance of the entries, row by row over ``rows``)."""
    AB = np.hstack([A, B])
    n = A.shape[0]
    rng = np.random.default_rng(seed)
    for _ in range(draws):
        M = AB.copy()
        M[list(rows)] += (L @ rng.standard_normal(L.shape[1])).reshape(len(rows), -1)
        yield M[:, :n], M[:, n:]


def confidence_of_fit(A, B, C, cov, rows, K_new, K_in_use, Q, R, *, draws: int = DRAWS,
                      seed: int = 0) -> ConfidenceOfFit:
    """Draw ``[A B]`` on ``rows`` from N(fit, ``cov``) (seeded); for each, the cost gap of
    ``K_new`` and whether it costs less than ``K_in_use`` (a draw neither gain stabilizes
    counts against the new gain; one only the new gain stabilizes, for it)."""
    if not np.all(np.isfinite(cov)):
        return ConfidenceOfFit(math.inf, math.inf, 0.0, 0)
    w, V = np.linalg.eigh(0.5 * (cov + cov.T))
    L = V * np.sqrt(np.clip(w, 0.0, None))
    gaps, better = [], 0
    for A_d, B_d in draw_models(A, B, L, rows, draws, seed):
        system = augment(A_d, B_d, C)
        try:
            K_star, _ = lqr_pi(system, Q, R)
            j_star = closed_loop_cost(system, K_star, Q, R)
            j_new = closed_loop_cost(system, K_new, Q, R)
            j_old = closed_loop_cost(system, K_in_use, Q, R)
        except (ValueError, np.linalg.LinAlgError):
            gaps.append(math.inf)
            continue
        gaps.append((j_new - j_star) / j_star if math.isfinite(j_new) else math.inf)
        better += bool(j_new < j_old or (math.isfinite(j_new) and not math.isfinite(j_old)))
    g = np.sort(np.array(gaps))
    q = float(g[min(len(g) - 1, int(CONFIDENCE_QUANTILE * len(g)))])
    mean = float(np.mean(g)) if np.all(np.isfinite(g)) else math.inf
    return ConfidenceOfFit(mean, q, better / draws, draws, tuple(float(x) for x in g))


def solve_antithetic(data: AntitheticData, Q, R, K_in_use) -> LearningResult:
    """The run's result (module docstring): accepted only when the fit converged and the
    draws from its covariance support the new gain. Never raises on data."""
    Q, R = np.asarray(Q, float), np.asarray(R, float)
    K_in_use = np.asarray(K_in_use, float)

    def rejected(code: str, reason: str, K=None, details=None) -> LearningResult:
        return LearningResult(False, reason, code, K, None, 0, False,
                              details=details or {})

    try:
        y, u = odd_part(data.y_plus, data.u_plus, data.y_minus, data.u_minus)
    except ValueError as exc:
        return rejected(OE_FIT_FAILED, f"output error: {exc}")
    taken = np.isfinite(y)
    if data.n_missing_steps or not np.all(np.isfinite(u)):
        return rejected(OE_FIT_FAILED, f"output error: {data.n_missing_steps} sensor periods "
                        "missing from the windows")
    std = noise_std(y)
    fit = fit_output_error(y, u, data.A0, data.B0, rows=DYNAMIC_ROWS,
                           derivative_rows=data.derivative_rows, std=std, h=data.h_s)
    n_read = int(taken.sum())
    dof = max(1, n_read - fit.covariance.shape[0] - data.A0.shape[0])
    chi2 = fit.cost / dof if math.isfinite(fit.cost) else math.inf
    details = {"method": "output_error", "iterations": fit.iterations, "chi2_per_dof": chi2,
               "noise_std": std.tolist(), "n_samples": fit.n_samples, "readings": n_read,
               "A": fit.A.tolist(), "B": fit.B.tolist()}
    if not fit.ok:
        return rejected(OE_FIT_FAILED, fit.reason, details=details)
    try:
        K, P = lqr_pi(augment(fit.A, fit.B, data.C), Q, R)
    except (ValueError, np.linalg.LinAlgError) as exc:
        return rejected(OE_FIT_FAILED, f"output error: the fitted model has no LQR-PI gain "
                        f"({exc})", details=details)
    cov = fit.covariance * max(1.0, chi2)
    conf = confidence_of_fit(fit.A, fit.B, data.C, cov, DYNAMIC_ROWS, K, K_in_use, Q, R,
                             seed=data.seed)
    details.update(predicted_gap=conf.expected_gap, predicted_gap_p90=conf.gap_quantile,
                   better_fraction=conf.better_fraction)
    if not conf.expected_gap <= data.max_gap:
        return rejected(OE_NOT_SUPPORTED, f"data do not support the gain: its expected cost "
                        f"gap is {conf.expected_gap:.2g} over the fit's uncertainty (bar "
                        f"{data.max_gap:.2g})", K, details)
    if conf.better_fraction <= 1.0 - CONFIDENCE_QUANTILE:
        return rejected(OE_NOT_BETTER, f"data say the gain in use is better (on "
                        f"{100 * (1 - conf.better_fraction):.0f} % of the fit's uncertainty)",
                        K, details)
    return LearningResult(True, None, "", K, P, fit.iterations, True, rank=fit.covariance.shape[0],
                          n_unknowns=fit.covariance.shape[0], n_intervals=fit.n_samples,
                          details=details)
