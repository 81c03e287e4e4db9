"""Checks applied to every learning result before use, each with a reason the autopilot reports.

Codes (``LearningResult.reason_code``):

- ``k0_not_admissible``: the initial gain has no integral action. The augmented ``A`` of
  eq. (15) has an eigenvalue at 0 (the integrator, its last column is zero), so ``A - B K0``
  keeps it unless ``K0`` has a nonzero ``K_I`` column: ``K0 = 0`` (the paper's Remark 11) is
  never admissible.
- ``non_finite``: data, gain or an iterate holds NaN or inf.
- ``not_enough_data``: fewer rows than unknowns.
- ``rank_deficient``: ``rank [I_zz, I_zv] < q + m n_z`` (Jiang & Jiang 2012, Lemma 6; the
  paper's Remark 7), e.g. identical excitation on both inputs (35 of 42 on the VFA).
- ``k0_not_stabilizing``: the first policy evaluation gives a ``P_0`` that is clearly
  indefinite: by Lyapunov's theorem the data show ``A - B K0`` is not Hurwitz.
- ``p_not_psd``: the final ``P`` has a clearly negative eigenvalue (below ``-1e-3`` times
  its largest diagonal entry by default).
- ``not_converged``: the stopping rule was not met within the iteration limit, or the iterates
  grew without bound.
"""

from __future__ import annotations

import numpy as np

K0_NOT_ADMISSIBLE = "k0_not_admissible"
NON_FINITE = "non_finite"
NOT_ENOUGH_DATA = "not_enough_data"
RANK_DEFICIENT = "rank_deficient"
K0_NOT_STABILIZING = "k0_not_stabilizing"
P_NOT_PSD = "p_not_psd"
NOT_CONVERGED = "not_converged"


def k0_problem(K0, n_z: int, m: int, n_integral: int) -> str | None:
    """Reason text when ``K0`` cannot start the policy iteration, else ``None``.

    ``n_integral`` is the number of trailing ``z`` entries that are tracking errors ``e``
    (``p``); their columns of ``K0`` are the integral gain ``K_I``.
    """
    K0 = np.asarray(K0, float)
    if K0.shape != (m, n_z):
        return f"K0 has shape {K0.shape}, expected {(m, n_z)}"
    if not np.all(np.isfinite(K0)):
        return "K0 is not finite"
    K_I = K0[:, n_z - n_integral:]
    if not np.any(K_I):
        what = "K0 = 0" if not np.any(K0) else "K0 has no integral gain (K_I = 0)"
        return (f"{what} is not admissible: the augmented A has an integrator eigenvalue at 0 "
                "that only integral action moves; start from a stabilizing gain")
    return None


def psd_problem(P, rel_tol: float = 1e-3) -> str | None:
    """Reason text when symmetric ``P`` has an eigenvalue below ``-rel_tol * max(diag P)``.

    Tested by a Cholesky factorization of ``P + rel_tol max(diag P) I`` (it exists exactly when
    no eigenvalue is below the threshold); the eigenvalues are computed only for the message.
    """
    if not np.isfinite(P.sum()):
        return "P is not finite"
    shift = rel_tol * max(float(np.max(np.diagonal(P))), 1e-300)
    try:
        np.linalg.cholesky(P + shift * np.eye(P.shape[0]))
        return None
    except np.linalg.LinAlgError:
        eig = np.linalg.eigvalsh(P)
        return (f"P is not positive semidefinite (min eigenvalue {eig[0]:.3g}, "
                f"max {eig[-1]:.3g})")


def data_problem(arrays) -> str | None:
    """Reason text when any data array is not finite."""
    for a in arrays:
        if not np.isfinite(a.sum()):  # NaN and inf propagate into the sum
            return "the learning data contain non-finite values"
    return None
