"""The interface every learning method implements, and the job it hands to the solver.

A learning method turns flight data into a proposed gain. The autopilot's learning run
(``autopilot.learning_run``) owns everything else: when a run may start, its stages, its
excursion stop, the hand-off to the solver process, and the checks that decide whether the
result flies (``autopilot.gains.judge``, the same for every method). A method implements five
things, each a plain function of its arguments (no clock, no bus):

``refusal(s)``
    Why this method cannot run with these settings (a reason for the ground station's NACK),
    or None.
``begin(s, h, seed, t_s)``
    A new episode: an object with ``phase`` (``hfa_bus.LearningPhase``: EXCITATION until its
    data are complete, then SOLVING), ``progress`` (0..1), ``settings.seed`` and
    ``settings.window_s``, ``data()``, ``finish(result)`` and ``abort(reason)``
    (``autopilot.episode.Episode`` is one), and a one-line description of what it will fly,
    with ``{stage}`` where the run puts "stage i/n".
``record(ep, m, burst, zs, last)``
    One control step's data into the episode (only called while it is in EXCITATION): the
    measurement, the plant's sub-samples, this step's z (``autopilot.z_sources.StepZ``) and
    what the previous step left (``LastStep``, None after an engagement).
``exploration(ep, m)``
    The excitation added to the control rate v at this step (rad/s per input).
``job(ep, s, K_in_use, z_sources)``
    A :class:`SolveJob` for the episode's data: picklable, so that it runs in the solver
    process (its ``solve`` must be a module-level function).

A method is registered under an ``IRL_METHOD`` number (``autopilot.methods.register``); users
add their own from a module (``python -m autopilot run --method-plugin pkg.mod:attr``) or a
package's ``hfa_sitl.learning_methods`` entry point. ``docs/learning/adding-a-method.md``
walks through one.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from autopilot.boundary import Burst, Measurement
from autopilot.learning.results import LearningResult
from autopilot.settings import ControlSettings
from autopilot.z_sources import LastStep, StepZ, ZSources


@dataclass(frozen=True)
class SolveJob:
    """``solve(data, Q, R, K0, **options)``: one learning solve, run off the control path."""

    solve: Callable[..., LearningResult]
    data: Any
    Q: np.ndarray
    R: np.ndarray
    K0: np.ndarray
    """The gain the episode flew (the behaviour gain)."""
    options: dict = field(default_factory=dict)

    def run(self) -> LearningResult:
        return self.solve(self.data, self.Q, self.R, self.K0, **self.options)

    def timed(self) -> tuple[LearningResult, float]:
        """The result and the solve's wall time in s."""
        t0 = time.perf_counter()
        result = self.run()
        return result, time.perf_counter() - t0


@runtime_checkable
class LearningMethod(Protocol):
    """See the module docstring."""

    name: str

    def refusal(self, s: ControlSettings) -> str | None: ...

    def begin(self, s: ControlSettings, h: float, seed: int, t_s: float) -> tuple[Any, str]: ...

    def record(self, ep: Any, m: Measurement, burst: Burst | None, zs: StepZ,
               last: LastStep | None) -> None: ...

    def exploration(self, ep: Any, m: Measurement) -> np.ndarray: ...

    def job(self, ep: Any, s: ControlSettings, K_in_use: np.ndarray,
            z_sources: ZSources) -> SolveJob: ...
