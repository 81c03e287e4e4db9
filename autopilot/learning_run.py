"""A learning run's life: its stages, its episode, the hand-off to the solver, its end.

A run is one request (one progress, one final result): an episode from the gain in use (from
K0 with ``learn_from_k0``, the paper's protocol) followed by ``refine_stages`` episodes, each
from the gain the previous one learned, started once the loop has settled for ``settle_s``
under it. The episodes are the chosen method's (``autopilot.methods``); the run asks it for
the solver's job when the data are complete, judges the result with the checks every method
shares (``gains.judge``, once per result), and offers it to the gain book. A rejected
refinement ends the run keeping the gain of the last accepted stage.

Every way a run ends early goes through :meth:`LearningRun.abort` (a stop request, an
excursion, a solver error, lost sensors, a method that raised): the episode is aborted, K0
stops flying, no next stage is due, the mode machine is told, and the reason is said. The
method is called through :meth:`record`, :meth:`exploration` and :meth:`pending_job`, which
turn a method's exception into such an end (the control loop never throws; a user's method
may).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from autopilot.gains import GainBook, judge
from autopilot.learning.results import LearningResult
from autopilot.methods import LearningMethod, SolveJob, method
from autopilot.modes import ModeMachine
from autopilot.settings import ControlSettings
from autopilot.z_sources import ZSources
from hfa_bus import AutopilotMode, LearningPhase


class LearningRun:
    """The current (or last) learning run of one core."""

    def __init__(self, s: ControlSettings, gains: GainBook, modes: ModeMachine,
                 events: list[str]) -> None:
        self.s = s
        self.gains = gains
        self.modes = modes
        self.events = events
        self.episode: Any = None
        """The current or last episode (``phase``, ``progress``, ``data()``...)."""
        self.last_result: LearningResult | None = None
        """The last result as judged (what was applied or why not)."""
        self.runs = 0
        """Runs started since start (each run's episodes take their seeds from it)."""
        self.stage = 0
        self.applied = False
        """Whether the current (or last) run applied a gain in any stage."""
        self._next_stage_t: float | None = None
        self._verdict: LearningResult | None = None

    @property
    def method(self) -> LearningMethod:
        return method(self.s.method)

    @property
    def stages(self) -> int:
        return 1 + self.s.refine_stages

    @property
    def learning(self) -> bool:
        return self.modes.mode is AutopilotMode.LEARNING

    @property
    def exciting(self) -> bool:
        ep = self.episode
        return ep is not None and ep.phase is LearningPhase.EXCITATION

    def refusal(self) -> str | None:
        """Why the configured method cannot run, or None (unknown methods included)."""
        try:
            return self.method.refusal(self.s)
        except KeyError:
            return f"IRL_METHOD {self.s.method} is no registered learning method"

    def start(self, h: float, t_s: float) -> str | None:
        """A run starts (the mode machine has just entered LEARNING); None, or why the
        method could not begin (the run is then over)."""
        self.runs += 1
        self.stage = 0
        self.applied = False
        self._next_stage_t = None
        self.gains.fly_k0(self.s.learn_from_k0)
        return self._begin_episode(h, t_s)

    def _begin_episode(self, h: float, t_s: float) -> str | None:
        seed = self.s.seed + 1000 * self.runs + self.stage
        try:
            self.episode, text = self.method.begin(self.s, h, seed, t_s)
            text = text.format(stage=f"stage {self.stage + 1}/{self.stages}")
        except Exception as exc:  # a user's method: the run ends, the loop goes on
            why = f"learning method failed to begin: {type(exc).__name__}: {exc}"
            self.abort(why, f"learning rejected: {why}")
            return why
        what = "learning started" if self.stage == 0 else "refinement started"
        self.events.append(f"{what} ({text})")
        return None

    def maybe_next_stage(self, h: float, t_s: float) -> bool:
        """Begin the next stage's episode when it is due; whether one began."""
        if self._next_stage_t is None or t_s < self._next_stage_t or not self.learning:
            return False
        self._next_stage_t = None
        return self._begin_episode(h, t_s) is None

    @property
    def progress(self) -> float:
        """0..1 over the whole run (all stages)."""
        ep = self.episode
        if ep is None:
            return 0.0
        if not self.learning:
            return 1.0
        return min(1.0, (self.stage + ep.progress) / self.stages)

    def pending_job(self, K_in_use: np.ndarray, z_sources: ZSources) -> SolveJob | None:
        """The solver's job once the episode's data are complete, else None."""
        ep = self.episode
        if ep is None or ep.phase is not LearningPhase.SOLVING or ep.result is not None:
            return None
        try:
            return self.method.job(ep, self.s, K_in_use, z_sources)
        except Exception as exc:
            self._method_failed("job", exc)
            return None

    def record(self, m, burst, zs, last) -> None:
        """This step's data into the episode (the method's ``record``)."""
        try:
            self.method.record(self.episode, m, burst, zs, last)
        except Exception as exc:
            self._method_failed("record", exc)

    def exploration(self, m) -> np.ndarray | None:
        """The excitation to add to v now, or None if the method failed (run ended)."""
        try:
            w = np.asarray(self.method.exploration(self.episode, m), float)
        except Exception as exc:
            self._method_failed("exploration", exc)
            return None
        if w.shape != (self.gains.K0.shape[0],) or not np.all(np.isfinite(w)):
            self._method_failed("exploration", ValueError(f"not {self.gains.K0.shape[0]} "
                                                          "finite rates"))
            return None
        return w

    def _method_failed(self, what: str, exc: Exception) -> None:
        why = f"learning method failed ({what}): {type(exc).__name__}: {exc}"
        self.abort(why, f"learning rejected: {why}")

    def judge(self, result: LearningResult) -> LearningResult:
        """The verdict on a solver's result (``gains.judge``); a verdict is not judged
        again (the service judges before it persists, then finishes with the verdict)."""
        if result is not self._verdict:
            self._verdict = judge(result, self.gains.K0.shape)
        return self._verdict

    def takes_result(self) -> bool:
        """Whether a result is still wanted (not stopped, aborted or failsafe meanwhile)."""
        ep = self.episode
        return ep is not None and ep.phase is LearningPhase.SOLVING and self.learning

    def finish(self, verdict: LearningResult, t_s: float) -> bool:
        """Apply an accepted verdict; returns whether it was applied (see the module)."""
        ep = self.episode
        ep.finish(verdict)
        self.last_result = verdict
        applied = self.gains.offer(verdict)
        label = "learned gain" if self.stage == 0 else "refined gain"
        if applied:
            self.applied = True
            self.events.append(f"{label} applied ({verdict.iterations} it, "
                               f"rank {verdict.rank}/{verdict.n_unknowns})")
        else:
            self.events.append(f"{'learning' if self.stage == 0 else 'refinement'} "
                               f"rejected: {verdict.reason}")
        if applied and self.stage + 1 < self.stages:
            self.stage += 1
            self._next_stage_t = t_s + self.s.settle_s
            return applied
        self.modes.learning_finished(self.applied)
        return applied

    def abort(self, reason: str, event: str) -> None:
        """End the run early (see the module docstring)."""
        ep = self.episode
        if ep is not None and ep.phase in (LearningPhase.EXCITATION, LearningPhase.SOLVING):
            ep.abort(reason)
        self.gains.fly_k0(False)
        self._next_stage_t = None
        self.modes.learning_finished(self.applied)
        self.events.append(event)
