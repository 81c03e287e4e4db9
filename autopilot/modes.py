"""The autopilot's mode machine (pure: events in, mode and outcomes out).

    NO_PLANT --sensors--> HOLD | HOLD_LEARNED (a learned gain is in use)
    HOLD, HOLD_LEARNED, BASELINE --learn (steady)--> LEARNING
    LEARNING --accepted--> HOLD_LEARNED;  --rejected / stopped--> the mode before
    HOLD, HOLD_LEARNED --baseline--> BASELINE --hold--> HOLD | HOLD_LEARNED
    any flying mode --sensors lost--> FAILSAFE --sensors--> HOLD | HOLD_LEARNED

Requests that cannot be served return a refused ``Outcome`` with a reason
and change nothing.
"""

from __future__ import annotations

from autopilot.outcome import Outcome
from hfa_bus import AutopilotMode

FLYING = frozenset({AutopilotMode.HOLD, AutopilotMode.HOLD_LEARNED, AutopilotMode.BASELINE,
                    AutopilotMode.LEARNING})


class ModeMachine:
    """Mode state and its transitions."""

    def __init__(self, has_learned_gain: bool = False) -> None:
        self.mode = AutopilotMode.NO_PLANT
        self.has_learned_gain = has_learned_gain
        self._before_learning = AutopilotMode.HOLD
        self.transitions = 0

    def _set(self, mode: AutopilotMode) -> None:
        if mode is not self.mode:
            self.mode = mode
            self.transitions += 1

    def _hold_mode(self) -> AutopilotMode:
        return AutopilotMode.HOLD_LEARNED if self.has_learned_gain else AutopilotMode.HOLD

    # -- plant presence ---------------------------------------------------------------
    def sensors_ok(self) -> None:
        """Usable sensors arrived."""
        if self.mode in (AutopilotMode.NO_PLANT, AutopilotMode.FAILSAFE):
            self._set(self._hold_mode())

    def sensors_lost(self) -> None:
        """No usable sensors within the data timeout, or the plant's token vanished."""
        if self.mode in FLYING:
            self._set(AutopilotMode.FAILSAFE)

    # -- requests ---------------------------------------------------------------------
    def request_learning(self, steady: bool, steady_reason: str = "") -> Outcome:
        if self.mode in (AutopilotMode.NO_PLANT, AutopilotMode.FAILSAFE):
            return Outcome.denied("no plant: learning needs live sensors")
        if self.mode is AutopilotMode.LEARNING:
            return Outcome.denied("learning already running")
        if not steady:
            return Outcome.denied(f"not steady: {steady_reason}" if steady_reason
                                   else "not steady")
        self._before_learning = self.mode
        self._set(AutopilotMode.LEARNING)
        return Outcome.ok()

    def learning_finished(self, applied: bool) -> None:
        if self.mode is not AutopilotMode.LEARNING:
            return
        if applied:
            self.has_learned_gain = True
            self._set(AutopilotMode.HOLD_LEARNED)
        else:
            self._set(self._before_learning)

    def request_baseline(self) -> Outcome:
        if self.mode in (AutopilotMode.NO_PLANT, AutopilotMode.FAILSAFE):
            return Outcome.denied("no plant")
        if self.mode is AutopilotMode.LEARNING:
            return Outcome.denied("learning in progress: stop it first")
        self._set(AutopilotMode.BASELINE)
        return Outcome.ok()

    def request_hold(self) -> Outcome:
        if self.mode in (AutopilotMode.NO_PLANT, AutopilotMode.FAILSAFE):
            return Outcome.denied("no plant")
        if self.mode is AutopilotMode.LEARNING:
            return Outcome.denied("learning in progress: stop it first")
        self._set(self._hold_mode())
        return Outcome.ok()
