"""The gain book: which gain flies, why, and the one rule by which a learned gain replaces it.

The gain in use starts as the FACTORY gain: the model-based LQR-PI gain of the packaged
eta = 5 deg control model with the default weights (``baseline.factory_gain``), a design-time
gain as a manufacturer would ship; it stabilizes the linearizations from 0 to 18 deg (its
closed loop loses stability at 18.2 deg) and flies speed changes before any learning. Without
a model it is K0 (integral action on e plus climb-rate damping on h'; K0 = 0 is not
admissible, ``docs/theory/irl.md`` section 1), which has no feedback on the dihedral, so
speed changes are refused while it flies. A learned gain replaces the gain in use only
through :meth:`GainBook.offer`, after the checks every method's result goes through
(:func:`judge`). In BASELINE mode the model-based LQR-PI gain
flies; during the first episode of a ``learn_from_k0`` run (the paper's protocol) K0 does.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from autopilot.boundary import LEARNER_STATE_IDX
from autopilot.learning.results import GainHolder, LearningResult
from autopilot.settings import N_CTRL, ControlSettings
from hfa_bus import AutopilotMode

GAIN_K0 = "K0"
GAIN_FACTORY = "factory"
GAIN_LEARNED = "learned"

NOT_BETTER_TOL = 1e-3
"""Relative tolerance of the value check in ``worse_than_in_use``."""


def initial_gain(s: ControlSettings) -> np.ndarray:
    """K0: the model-based K_bar0 if chosen and available (Algorithm 2), else integral
    action on e plus climb-rate damping on h' (Algorithm 1; Algorithm 2's z_bar has no
    h', so its model-free K0 is integral-only)."""
    if s.algorithm == 2 and s.a2_model_k0 and s.k0_model is not None:
        return np.array(s.k0_model, float)
    K0 = np.zeros((N_CTRL, s.n_z()))
    K0[:, -1] = s.k0_integral
    if s.algorithm == 1:
        K0[:, LEARNER_STATE_IDX.index(2)] = s.k0_climb
    return K0


def start_gain(s: ControlSettings) -> tuple[np.ndarray, str]:
    """The gain a vehicle without a learned gain flies, and its name: the factory gain
    (Algorithm 1, with a model), the model-based K_bar0 (Algorithm 2), else K0."""
    if s.algorithm == 1 and s.factory_K is not None:
        return np.array(s.factory_K, float), GAIN_FACTORY
    K0 = initial_gain(s)
    if s.algorithm == 2 and s.a2_model_k0 and s.k0_model is not None:
        return K0, GAIN_FACTORY
    return K0, GAIN_K0


def state_feedback_view(s: ControlSettings, K: np.ndarray) -> np.ndarray | None:
    """The 2 x 8 gain on z = [x_c'; e] that ``K`` amounts to: ``K`` itself (Algorithm 1)
    or ``K_bar M_bar^+`` (Algorithm 2, exact when K_bar = K M_bar; needs the model; its
    design model has no h, so the h' column is 0)."""
    K = np.asarray(K, float)
    if s.algorithm == 1:
        return K
    if s.m_bar is None:
        return None
    return np.insert(K @ np.linalg.pinv(s.m_bar), LEARNER_STATE_IDX.index(2), 0.0, axis=1)


def worse_than_in_use(result: LearningResult) -> LearningResult:
    """Reject an accepted result whose own data say it is worse than the gain in use.

    Policy iteration (Kleinman; seed paper Lemma 1) makes the value matrices decrease,
    P* <= P_(i+1) <= P_i, and P_0 is the data's evaluation of the gain in use. A final
    trace(P) above trace(P_0) (beyond a small tolerance) means the data do not support the
    monotone improvement the algorithm guarantees, so the new gain is not applied. This is
    model-free. Seen with repeated episodes from an already near-optimal gain: accepted
    gains with cost gaps up to 4.4 before this check. A result without a value history
    (fewer than two P_i) passes.
    """
    if not result.accepted or len(result.P_history) < 2:
        return result
    first = float(np.trace(result.P_history[0]))
    last = float(np.trace(result.P_history[-1]))
    if math.isfinite(first) and math.isfinite(last) and last <= first * (1.0 + NOT_BETTER_TOL):
        return result
    return dataclasses.replace(
        result, accepted=False, reason_code="not_better",
        reason=f"data say the new gain is no better (trace P {last:.4g} vs {first:.4g})")


def judge(result: LearningResult, shape: tuple[int, int]) -> LearningResult:
    """The checks every learning method's result passes before it may fly, whatever the
    method: a finite gain of the right shape, and not worse than the gain in use by the
    result's own value history (:func:`worse_than_in_use`). A rejection keeps its reason."""
    if result.accepted and (result.K is None or np.shape(result.K) != shape
                            or not np.all(np.isfinite(result.K))):
        return dataclasses.replace(
            result, accepted=False, reason_code="bad_gain",
            reason=f"the result's gain is not a finite {shape[0]} x {shape[1]} matrix")
    return worse_than_in_use(result)


class GainBook:
    """The gain in use, where it came from, and the gain a learning episode flies."""

    def __init__(self, s: ControlSettings, learned_K: np.ndarray | None = None) -> None:
        self.s = s
        self.K0 = initial_gain(s)
        K_start, self.source = start_gain(s)
        if learned_K is not None and np.shape(learned_K) == self.K0.shape:
            K_start, self.source = learned_K, GAIN_LEARNED
        self.holder = GainHolder(K_start)
        self.updates = 0
        """Gains applied since start."""
        self._behaviour_K: np.ndarray | None = None
        """K0 while a run's first episode flies it (``learn_from_k0``), else None."""

    @property
    def learned(self) -> bool:
        return self.source == GAIN_LEARNED

    def in_use(self, mode: AutopilotMode) -> np.ndarray:
        """The gain flying now: the baseline in BASELINE, K0 during a ``learn_from_k0``
        run's first episode, else the holder's."""
        if mode is AutopilotMode.BASELINE and self.s.baseline_K is not None:
            return self.s.baseline_K
        if self._behaviour_K is not None and mode is AutopilotMode.LEARNING:
            return self._behaviour_K
        return self.holder.K

    def fly_k0(self, on: bool) -> None:
        """Fly K0 for the episode about to start (on), or stop flying it."""
        self._behaviour_K = self.K0.copy() if on else None

    def offer(self, verdict: LearningResult) -> bool:
        """Apply a judged result (:func:`judge`) if accepted; returns whether applied."""
        self._behaviour_K = None  # K0 flies a run's first episode only
        applied = self.holder.offer(verdict)
        if applied:
            self.updates += 1
            self.source = GAIN_LEARNED
        return applied

    def reconfigure(self, s: ControlSettings) -> None:
        """New settings: a new K0 and, unless a learned gain flies, a new start gain."""
        self.s = s
        self.K0 = initial_gain(s)
        if self.source != GAIN_LEARNED:
            K_start, self.source = start_gain(s)
            self.holder = GainHolder(K_start)
