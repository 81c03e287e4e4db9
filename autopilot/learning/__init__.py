"""Model-free IRL learning core of the velocity hold (seed paper Section III, corrected).

Pure library: no network, threads or clocks. Time is data (``t``, ``dt`` arguments).

What a caller (the autopilot service) does
------------------------------------------
1. Configure: ``settings = presets.ALGORITHM1`` (or ``ALGORITHM2``), ``Q, R =
   presets.default_weights()`` (Algorithm 2: ``Q_bar = algorithm2.measured_cost(6, 2, 1)``),
   and a stabilizing initial gain ``K0`` (configured or the last learned one; ``K0 = 0`` is
   always rejected). The gain in use lives in a :class:`GainHolder`.
2. Start an episode at time ``t0``: ``acc = settings.accumulator(n_z, m, episode_start_s=t0)``
   and ``exc = settings.excitation(m, seed)``. For Algorithm 2 keep a
   :class:`ParameterizationFilters` running (``step(u, y, dt)`` every control step; it also
   provides ``z_bar(e)`` for the controller).
3. Every control step (period ``settings.sample_step_s``) feed ONE sample:
   ``acc.add(t, z, v)`` with ``z = [x_p'; e]`` (7 numbers: state rates of
   [V, alpha, theta, q, eta, eta_dot] and ``e = V - V_cmd``; Algorithm 1) or
   ``z = filters.z_bar(e)`` (19 numbers; Algorithm 2), and ``v`` the actuator rates of
   [delta_ao, delta_ec] (rad/s): the MEASURED rates when available, else the applied rate
   of the velocity-form law (:func:`autopilot.controller.integrate_rate`), which meanwhile
   flies ``v = -K0 z + exc(t)``. ``add`` returns True when an interval closed; ``acc.full`` says the
   window is complete. Non-finite samples and timing gaps drop the interval in progress.
4. Off the control path: ``result = learn_state_feedback(acc.data(), Q, R, K0)`` (or
   ``learn_output_feedback(acc.data(), Q_bar, R, K_bar0)``): a :class:`LearningResult` with
   ``accepted``, ``reason`` / ``reason_code`` (see :mod:`.checks`), ``K``, ``P``,
   ``iterations``, ``K_history`` / ``P_history``, ``rank`` / ``n_unknowns``,
   ``condition_number``, ``residual``.
5. ``holder.offer(result)`` changes the gain only when accepted (the autopilot's gain book,
   ``autopilot.gains``, does it after its own checks). Reason codes (:mod:`.checks`):
   ``k0_not_admissible`` (e.g. K0 = 0), ``non_finite``, ``not_enough_data``,
   ``rank_deficient`` (e.g. the same excitation on both inputs: rank 35 of 42),
   ``k0_not_stabilizing`` (the data say so), ``p_not_psd``, ``not_converged``.

Costs of a solve on this machine (``bench/bench_learning.py``): Algorithm 1 (N = 200) about
1.3 ms, Algorithm 2 (N = 400, 228 unknowns) about 13 ms; run them off the control path.
Algorithm 2's initial gain ``K_bar0`` must stabilize too: a previously learned ``K_bar``, an
integral-only gain on the ``e`` entry (model-free, but its slow loop gives poorly conditioned
data), or ``K0 @ M_bar`` from a model.

Noisy sensors (issue 15; not flown by the services yet): :mod:`.output_error` fits
``x' = A x + B u`` by output error to the odd part of two windows flown with mirrored
excitations (docs/learning/output-error.md: near the Cramer-Rao bound where the paper's
identity is lost in the noise).

Model-based pieces (baseline mode, tests, displays): :func:`augment`, :func:`lqr_pi`,
:func:`kleinman`, :func:`closed_loop_cost`, :func:`relative_cost_gap`,
:func:`parameterization_matrices` (M_u, M_y, M_bar), :func:`model_cost` (the paper's Q_bar).
"""

from .accumulator import IntervalAccumulator, IrlData, accumulate
from .algorithm1 import FactoredData, learn_state_feedback, solve_policy_iteration
from .algorithm2 import (
    ParameterizationFilters,
    filter_realization,
    learn_output_feedback,
    measured_cost,
    model_cost,
    parameterization_matrices,
)
from .augmented import (
    AugmentedSystem,
    augment,
    closed_loop_cost,
    dc_gain,
    integral_only_gain,
    is_stabilizing,
    kleinman,
    lqr_pi,
    relative_cost_gap,
)
from .excitation import SumOfSines, paper_eq38, sum_of_sines
from .presets import (
    ALGORITHM1,
    ALGORITHM2,
    PAPER_ALGORITHM1,
    PAPER_ALGORITHM2,
    PRESETS,
    LearningSettings,
    default_weights,
)
from .reference import naive_policy_iteration
from .results import GainHolder, LearningResult

__all__ = [
    "ALGORITHM1", "ALGORITHM2", "PAPER_ALGORITHM1", "PAPER_ALGORITHM2", "PRESETS",
    "AugmentedSystem", "FactoredData", "GainHolder", "IntervalAccumulator", "IrlData",
    "LearningResult", "LearningSettings", "ParameterizationFilters", "SumOfSines",
    "accumulate", "augment", "closed_loop_cost", "dc_gain", "default_weights",
    "filter_realization", "integral_only_gain", "is_stabilizing", "kleinman",
    "learn_output_feedback", "learn_state_feedback", "lqr_pi", "measured_cost", "model_cost",
    "naive_policy_iteration",
    "paper_eq38", "parameterization_matrices", "relative_cost_gap", "solve_policy_iteration",
    "sum_of_sines",
]
