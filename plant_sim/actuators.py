"""Actuator model: position limits and rate limits, with a zero-order-hold command.

Each physics step of length h moves every actuator toward its (clamped)
command:

- a command reachable within the step (|command - position| <= rate * h) is
  reached at the start of the step: the actuator is faster than the physics
  step resolves, so the input is a pure zero-order hold;
- otherwise the actuator slews at its rate limit for the whole step, a
  straight line from ``start`` to ``end`` that the integrator evaluates at its
  stage times, so rate-limited motion is exact rather than a staircase.

With ``ramp_s`` set (the plant service sets it to the command period), each
new command is reached by a straight ramp over ``ramp_s`` (a first-order
hold, as a servo with finite bandwidth does) instead of a jump: the input is
then continuous and its rate piecewise constant, which the IRL identity
z' = A z + B v needs (a staircase makes x_p' jump by B_p du at every command).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plant_sim.params import N_INPUTS, ActuatorLimits


@njit(cache=True)
def actuator_step(pos, cmd, rate_limit, h, start, end, rate, ramp):
    """One physics step of the actuators (module docstring); updates ``pos`` in place.

    ``ramp``: always move in a straight line (by at most ``rate_limit * h``),
    never jump, so a ramped command stays continuous to its end.
    """
    for i in range(pos.shape[0]):
        step = rate_limit[i] * h
        d = cmd[i] - pos[i]
        if ramp:
            start[i] = pos[i]
            end[i] = pos[i] + min(max(d, -step), step)
        elif d > step:
            start[i] = pos[i]
            end[i] = pos[i] + step
        elif d < -step:
            start[i] = pos[i]
            end[i] = pos[i] - step
        else:
            start[i] = cmd[i]
            end[i] = cmd[i]
        rate[i] = (end[i] - pos[i]) / h
        pos[i] = end[i]


@njit(cache=True)
def clamp_command(cmd, lower, upper, out, saturated):
    """Clamp ``cmd`` into ``out``; False (``out`` untouched) if any entry is not finite."""
    for i in range(cmd.shape[0]):
        if not math.isfinite(cmd[i]):
            return False
    for i in range(cmd.shape[0]):
        v = min(max(cmd[i], lower[i]), upper[i])
        saturated[i] = v != cmd[i]
        out[i] = v
    return True


@njit(cache=True)
def ramp_slew(command, position, rate_limit, ramp_s, out):
    """``out = min(rate_limit, |command - position| / ramp_s)``: the rate that reaches the
    command in one ramp (compiled: it runs at every command)."""
    for i in range(command.shape[0]):
        out[i] = min(rate_limit[i], abs(command[i] - position[i]) / ramp_s)


class Actuators:
    """Rate- and position-limited actuators (pure; time enters only as ``dt``)."""

    def __init__(self, limits: ActuatorLimits, initial, ramp_s: float | None = None) -> None:
        if ramp_s is not None and not (math.isfinite(ramp_s) and ramp_s > 0):
            raise ValueError(f"command ramp must be positive, got {ramp_s}")
        self.ramp_s = ramp_s
        self.limits = limits
        self.lower = np.array(limits.lower, dtype=np.float64)
        self.upper = np.array(limits.upper, dtype=np.float64)
        self.rate_limit = np.array(limits.rate, dtype=np.float64)
        init = np.asarray(initial, dtype=np.float64)
        if init.shape != (N_INPUTS,) or not np.all(np.isfinite(init)):
            raise ValueError(f"initial actuator positions must be {N_INPUTS} finite values")
        self.position = np.clip(init, self.lower, self.upper)
        self.command = self.position.copy()
        self.rate = np.zeros(N_INPUTS)
        self.slew = self.rate_limit.copy()
        """Rate used for the current command: the limit, or the ramp's rate if slower."""
        self.rejected = 0
        """Count of commands refused for being non-finite or of the wrong size."""
        self.saturated = np.zeros(N_INPUTS, dtype=bool)
        """Which channels had their last command clamped to a position limit."""
        self._start = np.empty(N_INPUTS)
        self._end = np.empty(N_INPUTS)

    def set_command(self, command) -> bool:
        """Latch a new command (held until the next one), clamped to the position limits.

        Non-finite or malformed commands are refused and counted; the previous
        command stays. Returns whether the command was accepted.
        """
        try:
            cmd = np.asarray(command, dtype=np.float64)
        except (TypeError, ValueError):
            self.rejected += 1
            return False
        if cmd.shape != (N_INPUTS,) or not clamp_command(
                cmd, self.lower, self.upper, self.command, self.saturated):
            self.rejected += 1
            return False
        if self.ramp_s is not None:
            ramp_slew(self.command, self.position, self.rate_limit, self.ramp_s, self.slew)
        return True

    def advance(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """One step of length ``dt``; returns the (start, end) positions of the step."""
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"actuator step must be positive, got {dt}")
        actuator_step(self.position, self.command, self.slew, dt,
                      self._start, self._end, self.rate, self.ramp_s is not None)
        return self._start.copy(), self._end.copy()
