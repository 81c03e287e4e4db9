"""A toy learning method, added through ``autopilot.methods``' interface alone.

Dense least squares on the paper's eq. (26), written out here without the library's solver:
along the flown trajectory, for the policy ``K_i`` with value ``P_i`` and ``W = R K_{i+1}``,

    z'P_i z |_t^{t+T} - 2 int (v + K_i z)' W z dt = -int z'(Q + K_i' R K_i) z dt,

one row per interval; ``[p; vec W]`` from ``numpy.linalg.lstsq``, then ``K_{i+1} = R^-1 W``,
repeated a few times (Kleinman). It flies the built-in IRL episode (the same sum-of-sines
excitation and panels; ``autopilot.episode``) and is registered as ``IRL_METHOD`` 7 by
``python -m autopilot run --method-plugin tests.integration.services.toy_method:ToyLeastSquares``.
Its result goes through the same checks as every method (``autopilot.gains.judge``).
"""

from __future__ import annotations

import numpy as np

from autopilot.episode import Episode, EpisodeSettings
from autopilot.learning.results import LearningResult
from autopilot.methods import SolveJob

ITERATIONS = 8


def _ptilde(M: np.ndarray) -> np.ndarray:
    """``z'Mz = zhat . ptilde(M)`` with ``zhat = [z_a z_b, a <= b]`` (M symmetric)."""
    iu = np.triu_indices(M.shape[0])
    return np.where(iu[0] == iu[1], 1.0, 2.0) * M[iu]


def _unptilde(p: np.ndarray, n: int) -> np.ndarray:
    iu = np.triu_indices(n)
    P = np.zeros((n, n))
    P[iu] = np.where(iu[0] == iu[1], 1.0, 0.5) * p
    return P + np.triu(P, 1).T


def least_squares_policy_iteration(data, Q, R, K0) -> LearningResult:
    """``ITERATIONS`` policy iterations, each one least-squares solve (module docstring)."""
    n, m = data.n_z, data.m
    q = n * (n + 1) // 2
    I_zz = data.I_zz.reshape(-1, n, n)  # int z z' per interval
    K = np.asarray(K0, float)
    Ks, Ps = [K], []
    rank = 0
    for _ in range(ITERATIONS):
        X = np.hstack([data.delta_zz,
                       -2.0 * (data.I_zv + np.einsum("ca,iab->icb", K, I_zz).reshape(-1, m * n))])
        y = -data.I_zz_distinct @ _ptilde(Q + K.T @ R @ K)
        sol, _, rank, _ = np.linalg.lstsq(X, y, rcond=None)
        Ps.append(_unptilde(sol[:q], n))
        K = np.linalg.solve(R, sol[q:].reshape(m, n))
        Ks.append(K)
    ok = rank == X.shape[1] and bool(np.all(np.isfinite(K)))
    return LearningResult(
        accepted=ok, reason=None if ok else f"least squares rank {rank} of {X.shape[1]}",
        reason_code="" if ok else "rank_deficient", K=K, P=Ps[-1], iterations=ITERATIONS,
        converged=ok, K_history=tuple(Ks), P_history=tuple(Ps), rank=int(rank),
        n_unknowns=X.shape[1], n_intervals=data.n_intervals)


class ToyLeastSquares:
    """The learning method interface (``autopilot.methods.base``), nothing more."""

    name = "toy least squares"
    number = 7

    def refusal(self, s):
        return None if s.algorithm == 1 else "the toy learns on full state only"

    def begin(self, s, h, seed, t_s):
        k = max(1, round(s.interval_s / h))
        n = max(1, round(s.window_s / (k * h)))
        ep = Episode(EpisodeSettings(1, s.n_z(), 2, h, k, n, s.excitation_rms, s.band_rad_s,
                                     s.n_sines, seed), t_s)
        return ep, f"toy least squares, {{stage}}, {ep.settings.window_s:.1f} s"

    def record(self, ep, m, burst, zs, last):
        if last is not None and m.step == last.step + 1 and last.exploring:
            ep.add_step(m.step, zs.Z, zs.V, zs.h_sub)

    def exploration(self, ep, m):
        return ep.exploration(m.t_s)

    def job(self, ep, s, K_in_use, z_sources):
        return SolveJob(least_squares_policy_iteration, ep.data(), np.diag(s.q_diag),
                        np.diag(s.r_diag), K_in_use)
