"""The real-time actuator watchdog's clock (contract: ``ACTUATOR_WATCHDOG_S``).

How long the autopilot has left the plant's sensors unanswered, in wall time, counted only
while the plant itself runs and publishes:

- a look that comes more than ``own_pause_s`` later than one period (``period_s``, wall
  time) after the one before means that this process (or the whole machine) was not
  running; no sensors went out in that interval for the autopilot to answer, so it counts
  as one period, not as silence (the plant says so in its log: a loaded or suspended
  machine, not a silent autopilot);
- a paused plant publishes nothing and is owed nothing.

The plant service and the device bridge (``hfa_bus.hil.device_template``) look once a
period and arm the watchdog with the first command (``WatchdogState.COMMANDED``): before it,
and after a reset, the trim actuators are held already (``NO_COMMAND_YET``), so a plant that
starts before its autopilot answers has lost nothing. Pure: the caller passes in its clock's
readings.
"""

from __future__ import annotations

from dataclasses import dataclass

OWN_PAUSE_S = 0.05
"""Looks later than this beyond their period: the plant's own pause (five 100 Hz periods)."""


@dataclass
class CommandSilence:
    """Seconds of unanswered sensors, since the last command (see the module)."""

    own_pause_s: float = OWN_PAUSE_S
    silent_s: float = 0.0
    own_pauses: int = 0
    """How many of the plant's own pauses were left out."""
    last_own_pause_s: float = 0.0
    _last_look_s: float | None = None

    def commanded(self) -> None:
        """A valid command arrived: the silence ends."""
        self.silent_s = 0.0

    def look(self, now_s: float, period_s: float, publishing: bool = True) -> bool:
        """Count the time since the last look; True when it was the plant's own pause."""
        dt = 0.0 if self._last_look_s is None else max(now_s - self._last_look_s, 0.0)
        self._last_look_s = now_s
        paused_itself = publishing and dt - period_s > self.own_pause_s
        if paused_itself:
            self.own_pauses += 1
            self.last_own_pause_s = dt
            dt = period_s
        if publishing:
            self.silent_s += dt
        return paused_itself

    def own_pause_note(self, who: str) -> str:
        """What the log says of the last pause of ``who`` ("plant", "bridge")."""
        return (f"{who} loop paused {self.last_own_pause_s:.2f} s (machine busy or suspended):"
                " not counted against the autopilot")
