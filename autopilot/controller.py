"""The velocity-form LQR-PI controller: ``v = -K z`` integrated to the actuator command.

Seed paper eqs. (18)-(20) with ``irl-notes.md`` Section 1: with ``z = [x_p'; e]`` (Algorithm 1)
or ``z_bar = [zeta_u'; zeta_y'; e]`` (Algorithm 2) and ``e = y - y_cmd``, the law ``v = u' = -K z``
integrates to ``u = u(t0) - K_P (x_p - x_p(t0)) - K_I int e``: no trim values are needed, the
command starts where the actuator is (bumpless), and a gain switch changes only the slope.

The command ``u`` is the only integrator, so clamping it at the actuator limits is the
anti-windup (the integral action cannot wind up beyond the limit; leaving the limit is
immediate when ``v`` changes sign). A rate limit clips ``v``. A non-finite input, gain or step
holds the last good command. A reference change enters through ``e`` only.

Pure: ``update(t, features, output, dt) -> ControllerOutput``; no clock, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ControllerOutput:
    """One control step: the actuator ``command`` (rad), the applied rate ``rate`` (rad/s, after
    the rate limit and clamping: what the learner should log when no measured rate exists),
    which channels are ``saturated`` (at a position limit), and whether the step was ``held``
    (a non-finite input: the last good command repeated)."""

    command: np.ndarray
    rate: np.ndarray
    saturated: np.ndarray
    held: bool


class VelocityFormController:
    """``u_{k+1} = clip(u_k + dt * clip(-K z_k + excitation, +-rate_limit), lower, upper)``.

    Parameters
    ----------
    K : gain (m x n_z); the last ``n_outputs`` columns act on the tracking error ``e``.
    lower, upper : actuator position limits (rad), shape (m,).
    rate_limit : actuator rate limit (rad/s), shape (m,) or None.
    n_outputs : number of tracked outputs (1: the airspeed).
    """

    def __init__(self, K, lower, upper, rate_limit=None, n_outputs: int = 1):
        self.lower = np.array(lower, float)
        self.upper = np.array(upper, float)
        if self.lower.shape != self.upper.shape or np.any(self.lower >= self.upper):
            raise ValueError("actuator limits need lower < upper, one pair per input")
        self.rate_limit = None if rate_limit is None else np.array(rate_limit, float)
        self.n_outputs = n_outputs
        self._K = self._checked_gain(K)
        self.reference = np.zeros(n_outputs)
        self._u: np.ndarray | None = None
        self.n_held = 0

    @property
    def gain(self) -> np.ndarray:
        return self._K.copy()

    @property
    def command(self) -> np.ndarray | None:
        """The current command, or None before :meth:`start`."""
        return None if self._u is None else self._u.copy()

    def _checked_gain(self, K) -> np.ndarray:
        K = np.array(K, float)
        if K.ndim != 2 or K.shape[0] != self.lower.size or not np.all(np.isfinite(K)):
            raise ValueError(f"gain must be finite with {self.lower.size} rows, got {K.shape}")
        return K

    def set_gain(self, K) -> None:
        """Switch gains (bumpless in velocity form: the command does not jump)."""
        K = self._checked_gain(K)
        if K.shape != self._K.shape:
            raise ValueError(f"gain shape {K.shape} differs from {self._K.shape}")
        self._K = K

    def set_reference(self, reference) -> None:
        """New ``y_cmd`` (airspeed in ft/s for the velocity hold). Non-finite is refused."""
        ref = np.array(reference, float).reshape(self.n_outputs)
        if not np.all(np.isfinite(ref)):
            raise ValueError("reference must be finite")
        self.reference = ref

    def start(self, actuator_position) -> None:
        """Bumpless start: the command begins at the current (clamped) actuator position."""
        u = np.array(actuator_position, float).reshape(self.lower.shape)
        if not np.all(np.isfinite(u)):
            raise ValueError("actuator position must be finite to start")
        self._u = np.clip(u, self.lower, self.upper)

    def update(self, t: float, features, output, dt: float, excitation=None) -> ControllerOutput:
        """One step. ``features`` are the non-error entries of ``z`` (``x_p'`` or
        ``[zeta_u'; zeta_y']``), ``output`` is ``y``; ``z = [features; y - y_cmd]``.

        ``excitation`` (rad/s, shape (m,)) is added to ``v`` during learning (``v = -K z + e``).
        Never raises for bad numbers: returns the held command instead.
        """
        if self._u is None:
            raise RuntimeError("start() the controller from the actuator position first")
        m = self.lower.size
        z = np.concatenate([np.ravel(np.asarray(features, float)),
                            np.ravel(np.asarray(output, float)) - self.reference])
        ok = z.size == self._K.shape[1] and np.isfinite(dt) and dt > 0 and np.isfinite(t)
        if ok:
            v = -self._K @ z
            if excitation is not None:
                v = v + np.asarray(excitation, float)
            ok = bool(np.all(np.isfinite(v)))
        if not ok:
            self.n_held += 1
            sat = (self._u <= self.lower) | (self._u >= self.upper)
            return ControllerOutput(self._u.copy(), np.zeros(m), sat, True)
        if self.rate_limit is not None:
            v = np.clip(v, -self.rate_limit, self.rate_limit)
        u_new = np.clip(self._u + dt * v, self.lower, self.upper)
        rate = (u_new - self._u) / dt
        self._u = u_new
        sat = (u_new <= self.lower) | (u_new >= self.upper)
        return ControllerOutput(u_new.copy(), rate, sat, False)
