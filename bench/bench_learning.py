"""Learning solve times: Algorithm 1 (N = 200, 42 unknowns) and Algorithm 2 (N = 400, 228).

Subject: ``learn_state_feedback`` / ``learn_output_feedback`` (column-scaled pivoted QR of the
fixed data once, the reduced Kleinman step per iteration, all checks). Baseline, same data and
same run: the straightforward solver (rebuild ``Psi_i`` with the paper's full ``I_zz`` and call
``numpy.linalg.lstsq`` every iteration, column-scaled so that it converges at all on
Algorithm 2). Data: exact simulations of the linear VFA design model at eta = 5 deg with the
default presets. BLAS threads are whatever the environment sets (threadpoolctl is not
installed); run with ``OPENBLAS_NUM_THREADS=1`` for single-thread figures.
"""

from __future__ import annotations

import numpy as np

from autopilot.learning.algorithm1 import learn_state_feedback
from autopilot.learning.algorithm2 import (
    filter_realization,
    learn_output_feedback,
    model_cost,
    parameterization_matrices,
)
from autopilot.learning.augmented import lqr_pi
from autopilot.learning.presets import ALGORITHM1, ALGORITHM2, default_weights
from autopilot.learning.reference import naive_policy_iteration
from bench.common import BenchRow, median_time_s


def _data():
    from tests.unit.learning.episodes import algorithm1_data, algorithm2_data
    from tests.unit.learning.vfa import design_matrices, system

    s = system()
    Q, R = default_weights()
    K0 = lqr_pi(s, Q, 100 * R)[0]
    d1 = algorithm1_data(s, K0, ALGORITHM1, 0)
    A_p, B_p, C_p = design_matrices()
    Af, b = filter_realization(6)
    M_bar = parameterization_matrices(A_p, B_p, C_p, Af, b).M_bar
    d2 = algorithm2_data(A_p, B_p, C_p, Af, b, K0 @ M_bar, ALGORITHM2, 0, cold_filters=False)
    return (d1, Q, R, K0), (d2, model_cost(Q, M_bar), R, K0 @ M_bar)


def run() -> list[BenchRow]:
    (d1, Q, R, K0), (d2, Qb, R2, Kb0) = _data()
    rows = []
    for name, fast, data, Qx, Rx, Kx, goal, paper in (
        ("learning: Algorithm 1 solve (N=200, 42 unk.)", learn_state_feedback, d1, Q, R, K0,
         "<= 1 ms", 38.5),
        ("learning: Algorithm 2 solve (N=400, 228 unk.)", learn_output_feedback, d2, Qb, R2,
         Kb0, "<= 15 ms", 56.9),
    ):
        res = fast(data, Qx, Rx, Kx)
        t_fast = median_time_s(lambda f=fast, d=data, q=Qx, r=Rx, k=Kx: f(d, q, r, k),
                               repeats=31, warmup=3)
        t_naive = median_time_s(lambda d=data, q=Qx, r=Rx, k=Kx: naive_policy_iteration(
            d, q, r, k), repeats=7, warmup=1)
        K_naive = naive_policy_iteration(data, Qx, Rx, Kx)[0]
        agree = np.linalg.norm(res.K - K_naive) / np.linalg.norm(K_naive)
        rows.append(BenchRow(
            name=name, figure=t_fast * 1e3, unit="ms", baseline_name="rebuild Psi + lstsq",
            baseline=t_naive * 1e3, ratio=t_naive / t_fast, goal=goal,
            note=f"{res.iterations} iterations, accepted={res.accepted}, cond "
                 f"{res.condition_number:.1e}, K agrees with baseline to {agree:.1e}; "
                 f"paper (MATLAB) {paper} ms"))
    return rows


if __name__ == "__main__":
    from bench.common import format_table

    print(format_table(run()))
