"""The straightforward solver of eq. (26): the benchmark baseline and a test oracle.

Builds ``Psi_i = [delta_zz, -2 I_zz (I_{n+p} (x) K_i^T R) - 2 I_zv (I_{n+p} (x) R)]`` with the
paper's full ``N x n_z^2`` ``I_zz`` every iteration and solves ``Psi_i x = Phi_i`` by
``numpy.linalg.lstsq`` (optionally column-scaled; without scaling Algorithm 2's 228 columns
fail). No checks: not for flight use.
"""

from __future__ import annotations

import numpy as np

from .accumulator import IrlData


def _i_zv_kron(data: IrlData) -> np.ndarray:
    """``I_zv`` in the paper's column order ``int z (x) v`` (index ``b m + a``)."""
    N, m, n = data.n_intervals, data.m, data.n_z
    return data.I_zv.reshape(N, m, n).transpose(0, 2, 1).reshape(N, n * m)


def naive_policy_iteration(data: IrlData, Q, R, K0, tol: float = 1e-10, max_iter: int = 30,
                           column_scaling: bool = True):
    """Returns ``(K, P, iterations)`` by rebuilding ``Psi_i`` and calling lstsq each time."""
    n, m = data.n_z, data.m
    iu = np.triu_indices(n)
    I_zz = data.I_zz
    I_zv = _i_zv_kron(data)
    eye = np.eye(n)
    K = np.asarray(K0, float)
    P_old = None
    for it in range(1, max_iter + 1):
        Qi = Q + K.T @ R @ K
        # vec() is column-major in the paper: vec(K_{i+1}) stacks the columns of K (m x n).
        # z^T K_i^T R K_{i+1} z = (z (x) z)^T (I (x) K_i^T R) vec(K_{i+1});
        # v^T R K_{i+1} z = (z (x) v)^T (I (x) R) vec(K_{i+1}).
        psi = np.hstack([data.delta_zz,
                         -2 * I_zz @ np.kron(eye, K.T @ R) - 2 * I_zv @ np.kron(eye, R)])
        phi = -I_zz @ Qi.T.ravel()
        if column_scaling:
            s = np.linalg.norm(psi, axis=0)
            s[s == 0] = 1.0
            x = np.linalg.lstsq(psi / s, phi, rcond=None)[0] / s
        else:
            x = np.linalg.lstsq(psi, phi, rcond=None)[0]
        p = x[: iu[0].size]
        P = np.zeros((n, n))
        P[iu] = np.where(iu[0] == iu[1], p, p / 2)
        P = P + np.triu(P, 1).T
        K = x[iu[0].size:].reshape(n, m).T
        if P_old is not None and np.linalg.norm(P - P_old) <= tol * np.linalg.norm(P):
            return K, P, it
        P_old = P
    return K, P, max_iter
