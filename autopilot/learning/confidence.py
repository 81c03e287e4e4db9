"""Does a learned gain's own data support it? (model-free confidence; seed paper eq. (26)).

A least-squares fit always returns a gain; whether the data determine it is another matter.
With sensor noise, with data dominated by a transient, or with the plant's nonlinearity at
a large excitation, eq. (26) is solved for a gain the data do not pin down, and the usual
checks (rank, P positive semidefinite, convergence, monotone improvement) can all pass.

The check here asks the data twice: the window's even intervals and its odd intervals are
solved on their own, from the same behaviour gain. The two halves see the same excitation
and the same transient but independent noise, so their disagreement measures how much the
noise moves the answer. (A first-half/second-half split was tried first: from K0 the first
half is the slow transient of K0's loop and alone cannot show K0 stabilizing, although the
whole window learns the gain to 1e-8.) If the two gains differ by more than
``max_disagreement`` relative to the gain learned from the whole window, the whole-window
gain is not applied. Noise-free runs on the VFA agree to 1e-5..1e-3 (measured:
``tests/unit/learning``); noise large against the excitation makes the halves disagree
by tens of percent.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .accumulator import IrlData
from .algorithm1 import solve_policy_iteration
from .results import LearningResult

NOT_SUPPORTED = "not_supported"
DEFAULT_MAX_DISAGREEMENT = 0.05


def halves(data: IrlData) -> tuple[IrlData, IrlData]:
    """The even and the odd intervals of the window."""
    return data.rows(0, None, 2), data.rows(1, None, 2)


def solve_with_confidence(data: IrlData, Q, R, K0, *,
                          max_disagreement: float = DEFAULT_MAX_DISAGREEMENT,
                          **options) -> LearningResult:
    """:func:`solve_policy_iteration` on the whole window, then on each half; an accepted
    result is rejected (reason code ``not_supported``) when the halves' gains differ by
    more than ``max_disagreement`` of its norm, or when a half cannot be solved at all.
    ``max_disagreement <= 0`` skips the check. (An output-error run's confidence is its
    fit's covariance: ``antithetic.solve_antithetic``.)"""
    result = solve_policy_iteration(data, Q, R, K0, **options)
    if not result.accepted or max_disagreement <= 0:
        return result
    parts = [solve_policy_iteration(d, Q, R, K0, **options) for d in halves(data)]
    if not all(p.K is not None and np.all(np.isfinite(p.K)) for p in parts):
        why = "; ".join(p.reason or "" for p in parts if p.K is None)
        return dataclasses.replace(result, accepted=False, reason_code=NOT_SUPPORTED,
                                   reason=f"the data's halves give no gain ({why})")
    spread = float(np.linalg.norm(parts[0].K - parts[1].K) / np.linalg.norm(result.K))
    if spread > max_disagreement:
        return dataclasses.replace(
            result, accepted=False, reason_code=NOT_SUPPORTED,
            reason=f"data do not support the gain: its halves differ by {100 * spread:.0f} %")
    return result
