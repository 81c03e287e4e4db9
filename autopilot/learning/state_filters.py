"""State-variable filters: the learner's z and v from noisy, partly measured signals.

Real sensors give V, alpha, h, theta, eta and the rates q and eta_dot with noise, and only
some derivatives (an accelerometer for V', a vertical-speed sensor for h', the gyros for
theta' = q and eta' = eta_dot); alpha', q' and eta_dot' nobody measures. Every channel goes
through the same linear filter F(s) = (lam / (s + lam))^2, and the learner uses

    z_f = [F V', F alpha' = (F alpha)', F h', F q, (F q)', F eta_dot, (F eta_dot)', F e],
    v_f = F v,

where a measured derivative is filtered directly and a missing one is the exact derivative
of the filtered signal (the filter's own state, no numerical differentiation). For a linear
time-invariant plant the filters commute with the dynamics, so z_f' = A z_f + B v_f holds
exactly (the IRL identity of eq. (26) with the same A, B, hence the same P and K), while the
noise is cut above lam: white noise of std sigma sampled every h becomes std
sigma sqrt(h lam / 4) in F x and sigma sqrt(h lam^3 / 4) in (F x)'.

Per channel the filter is two first-order lags, a' = lam (s - a), b' = lam (a - b), output
b and its derivative lam (a - b), advanced exactly for an input linear between samples
(first-order hold), as the plant's ramped commands and sampled signals are.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla


def _foh(lam: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact step of the 2-state filter for an input linear over ``h``:
    ``xi_next = Ad xi + G0 s0 + G1 (s1 - s0)``."""
    A = np.array([[-lam, 0.0], [lam, -lam]])
    b = np.array([lam, 0.0])
    big = np.zeros((4, 4))
    big[:2, :2] = A
    big[:2, 2] = b
    big[2, 3] = 1.0 / h
    e = sla.expm(big * h)
    return e[:2, :2], e[:2, 2], e[:2, 3]


class StateVariableFilters:
    """``n`` channels of F(s) = (lam / (s + lam))^2, stepped together."""

    def __init__(self, n_channels: int, lam_rad_s: float) -> None:
        if not lam_rad_s > 0:
            raise ValueError(f"filter corner must be positive, got {lam_rad_s}")
        self.n = n_channels
        self.lam = float(lam_rad_s)
        self.xi = np.zeros((2, n_channels))
        self._last = np.zeros(n_channels)
        self._cache: dict[float, tuple] = {}
        self.started = False

    def reset(self, s) -> None:
        """Start at rest at the constant input ``s`` (value ``s``, derivative 0)."""
        s = np.asarray(s, float)
        self.xi[0] = s
        self.xi[1] = s
        self._last = s.copy()
        self.started = True

    def step(self, s_end, h: float) -> None:
        """Advance over ``h`` with the input going linearly from the last sample to
        ``s_end``."""
        key = round(h, 12)
        if key not in self._cache:
            if len(self._cache) > 8:
                self._cache.clear()
            self._cache[key] = _foh(self.lam, h)
        Ad, g0, g1 = self._cache[key]
        s_end = np.asarray(s_end, float)
        self.xi = Ad @ self.xi + np.outer(g0, self._last) + np.outer(g1, s_end - self._last)
        self._last = s_end.copy()

    def hold_from(self, channels, s_now) -> None:
        """The input of ``channels`` jumps to ``s_now`` here (a rate held constant over the
        coming step, not ramped from the last sample)."""
        self._last[channels] = s_now

    @property
    def value(self) -> np.ndarray:
        """F s for every channel."""
        return self.xi[1]

    @property
    def derivative(self) -> np.ndarray:
        """(F s)' = lam (a - b) for every channel."""
        return self.lam * (self.xi[0] - self.xi[1])
