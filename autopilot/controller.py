"""The velocity-form LQR-PI law's integrator: ``v = -K z`` integrated to the actuator command.

Seed paper eqs. (18)-(20) with ``docs/theory/irl.md`` section 1: with ``z = [x_c'; e]``
(Algorithm 1) or ``z_bar = [zeta_u'; zeta_y'; e]`` (Algorithm 2) and ``e = y - y_cmd``, the law
``v = u' = -K z`` integrates to ``u = u(t0) - K_P (x - x(t0)) - K_I int e``: no trim values are
needed, the command starts where the actuator is (bumpless), and a gain switch changes only
the slope.

The command ``u`` is the only integrator, so clamping it at the actuator limits is the
anti-windup (the integral action cannot wind up beyond the limit; leaving the limit is
immediate when ``v`` changes sign). A non-finite rate or step holds the last good command.
Pure; the core (``autopilot.core``) calls :func:`integrate_rate` once per control step.
"""

from __future__ import annotations

import math

import numpy as np


def integrate_rate(u: np.ndarray, v: np.ndarray, h: float, lower: np.ndarray,
                   upper: np.ndarray) -> tuple[np.ndarray, bool]:
    """``(clip(u + h v, lower, upper), False)``, or ``(u, True)`` (held) when that is not
    finite. ``u``, ``v``, ``lower``, ``upper``: one entry per input (rad, rad/s); ``h`` (s)."""
    u_new = u + v * h
    if math.isfinite(u_new.sum()):  # before the clamp: an infinite rate holds too
        return np.minimum(np.maximum(u_new, lower), upper), False
    return u, True
