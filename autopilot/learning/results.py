"""Result objects of the learning solvers and the holder of the gain in use.

A solver never applies anything: it returns a :class:`LearningResult`, accepted or rejected
with a reason, and the caller offers it to a :class:`GainHolder`, which changes the gain in use
only for an accepted result.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class LearningResult:
    """Outcome of one learning solve (Algorithm 1 or 2).

    Attributes
    ----------
    accepted : True when every check passed; only then may ``K`` be used.
    reason : why it was rejected (``None`` when accepted), one line for an operator.
    reason_code : a stable short code for the reason (see :mod:`.checks`), ``""`` if accepted.
    K : the learned gain ``K_{i+1}`` (m x n_z), or the last iterate when rejected (may be None).
    P : the last policy-evaluation matrix ``P_i`` (n_z x n_z).
    iterations : policy-evaluation steps performed.
    converged : the stopping rule ``||P_i - P_{i-1}||_F <= tol ||P_i||_F`` was met.
    K_history, P_history : ``K_0, K_1, ...`` and ``P_0, P_1, ...`` (the paper's Figs. 9-10, 14-15).
    rank, n_unknowns : numerical rank of the column-scaled data ``[I_zz, I_zv]`` and the number
        of unknowns ``q + m n_z`` (42 for Algorithm 1 on the VFA, 228 for Algorithm 2).
    condition_number : 1-norm condition estimate of the column-scaled data.
    residual : ``||Psi_i x - Phi_i|| / ||Phi_i||`` of eq. (26) at the last iteration.
    n_intervals : data rows used.
    details : method-specific figures (see the attribute).
    """

    accepted: bool
    reason: str | None
    reason_code: str
    K: np.ndarray | None
    P: np.ndarray | None
    iterations: int
    converged: bool
    K_history: tuple[np.ndarray, ...] = field(default=(), repr=False)
    P_history: tuple[np.ndarray, ...] = field(default=(), repr=False)
    rank: int = 0
    n_unknowns: int = 0
    condition_number: float = float("inf")
    residual: float = float("nan")
    n_intervals: int = 0
    details: dict = field(default_factory=dict, repr=False, compare=False)
    """Method-specific figures for the episode record (output error: the fit, its noise
    estimates and its confidence)."""


class GainHolder:
    """The gain in use. Changes only through :meth:`offer` with an accepted result.

    Keeps the results offered (accepted or not) in ``history`` for reporting.
    """

    def __init__(self, K):
        K = np.array(K, float)
        if not np.all(np.isfinite(K)):
            raise ValueError("initial gain must be finite")
        self._K = K
        self.history: list[LearningResult] = []

    @property
    def K(self) -> np.ndarray:
        """A copy of the gain in use."""
        return self._K.copy()

    def offer(self, result: LearningResult) -> bool:
        """Apply ``result.K`` if the result is accepted and fits; returns whether it was applied."""
        self.history.append(result)
        ok = (result.accepted and result.K is not None and result.K.shape == self._K.shape
              and bool(np.all(np.isfinite(result.K))))
        if ok:
            self._K = np.array(result.K, float)
        return ok
