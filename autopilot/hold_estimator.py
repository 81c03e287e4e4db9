"""A Kalman filter for the hold's z on noisy sensors (pure): ``z = x'`` from every sensor.

Why: the velocity-form law (``controller.py``, seed paper eq. (20)) integrates
``v = -K z``, so the noise of the derivative sensors enters the command integrated. On the
``typical`` sensors the accelerometer's V' and the vertical speed's h' alone make the
factory gain wander 0.3 deg rms (1.0 deg at most in 500 s) in dihedral with no excitation:
twice issue 15's excursion limit before any learning starts. Low-passing each channel
(the state-variable filters) cannot help: white noise passed by a low-pass still
integrates to a wander; only the position sensors (pitot, altimeter, attitude) bound it.

The filter fuses them through the design model written in derivative space, which needs
no trim. Its state is ``xi = [x; d]``: the seven states x (absolute, as measured) and the
derivatives of the model's dynamic rows ``d = (V', alpha', q', eta_dot')``
(``DYNAMIC_ROWS``). The kinematic rows are exact and absolute: ``h' = A[2] x``
(= V0 (theta - alpha)), ``theta' = q``, ``eta' = eta_dot``. So ``w = x' = W xi`` and

    x' = W xi,        d' = A_dyn W xi + B_dyn v (+ process noise),

with ``v = u'`` the actuator rates the plant reports (the law's own command, excitation
included). At rest ``w = 0`` and ``v = 0`` whatever the trim, so the filter is unbiased in
steady flight anywhere in the envelope: a model that is off only makes its transients less
accurate. Measured: the seven states, and the derivative sensors that are not the same
reading as a state (V', h'; theta' and eta' are the q and eta_dot gyros'). The noise of
each channel is estimated from its own readings (third differences,
``learning.antithetic.noise_std``), so the filter needs no data sheet.

What it does (``python -m studies.hold_wander``): the hold's dihedral wander on ``typical``
about halves on average (nonlinear plant, 6 seeds, 150 s: 0.42 to 0.23 deg rms), not on
every seed; what is left is chiefly the vertical speed's noise, which the gain's altitude
terms chase (``docs/learning/noisy-sensors.md``, "The hold on noisy sensors").

Discrete at the control step h (Van Loan), steady-state gain from the filtering Riccati
equation; one predict-correct per Sensors sample, and the law's z is the filtered state's
step, not the model's derivative ``W xi``:

    xi- = Fd xi + Gd v,   xi+ = xi- + L (y - H xi-),   z = [(x+ - x) / h; V_hat - V_ref],

so that the law's integral is ``-K x_hat``: bounded by the filter's error. (``W xi`` would
integrate the corrections ``L (y - H xi-)`` too, white noise again, and the velocity-form law
has a neutral direction, a family of trims at one airspeed, along which integrated noise
walks without bound: that is the wander above.) The filter takes over after
:data:`NOISE_SAMPLES` readings, converged by then (``HoldEstimator``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from autopilot.boundary import state_in_si
from autopilot.learning.antithetic import DYNAMIC_ROWS, KINEMATIC_DUPLICATES, noise_std

N_X = 7
N_XI = N_X + len(DYNAMIC_ROWS)
PROCESS_STD = (1.0, 0.01, 0.1, 0.1)
"""Default process noise of the dynamic rows (spectral density's square root, per
``DYNAMIC_ROWS``: ft/s^3, rad/s^3, rad/s^3, rad/s^3 per sqrt(Hz)), times ``HOLD_EST_Q``:
what the design model leaves out (the nonlinear plant, another trim, gusts)."""
NOISE_SAMPLES = 1000
"""Sensors samples the noise is estimated from before the filter takes over (10 s at
100 Hz); the filter is then run through them, so it takes over converged."""
INIT_MEAN_SAMPLES = 50
"""The filter starts from the mean of this many readings (and again after a reset)."""
START_COVARIANCE = 100.0
"""Its starting covariance: this times the steady-state one (10x the steady error std)."""
_SYMBOLS = ("V", "alpha", "h", "theta", "q", "eta", "eta_dot")
SUMMARY_STATES = (0, 2, 3, 4)
"""The states whose noise the take-over text names (V, h, theta, q: one per kind of sensor;
all of them would pass the 250 bytes a STATUSTEXT carries)."""
MIN_NOISE = 1e-9
"""Floor of a channel's noise std (exact sensors would make the Riccati equation singular)."""


def derivative_map(A: np.ndarray) -> np.ndarray:
    """``W`` (7 x 11): ``w = x' = W xi`` (dynamic rows read d, kinematic rows ``A[k] x``)."""
    W = np.zeros((N_X, N_XI))
    for k in range(N_X):
        if k in DYNAMIC_ROWS:
            W[k, N_X + DYNAMIC_ROWS.index(k)] = 1.0
        else:
            W[k, :N_X] = A[k]
    return W


def measured_channels(missing_derivatives: int) -> tuple[int, ...]:
    """The derivative channels the filter reads: measured, and not a state's own reading."""
    return tuple(i for i in range(N_X)
                 if not missing_derivatives >> i & 1 and i not in KINEMATIC_DUPLICATES)


@dataclass(frozen=True)
class FilterDesign:
    """The discrete filter: ``Fd``, ``Gd``, gain ``L``, measurement ``H``, map ``W``, which
    derivative channels it reads, and the noise std it was designed for (per row of H)."""

    Fd: np.ndarray
    Gd: np.ndarray
    L: np.ndarray
    H: np.ndarray
    W: np.ndarray
    derivative_channels: tuple[int, ...]
    noise_std: np.ndarray
    h_s: float
    Qd: np.ndarray
    R: np.ndarray
    P: np.ndarray
    """The steady-state a-priori covariance (the Riccati solution)."""


def design(A, B, noise: np.ndarray, derivative_channels: tuple[int, ...], h_s: float,
           q_scale: float = 1.0) -> FilterDesign:
    """The steady-state filter for the model ``(A, B)`` (imperial, 7 states, 2 inputs),
    measurement noise std ``noise`` (the 7 states, then ``derivative_channels``), step
    ``h_s``. ``ValueError`` if the Riccati equation has no stabilizing solution."""
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    if A.shape != (N_X, N_X) or B.shape != (N_X, 2):
        raise ValueError(f"the filter needs a 7-state, 2-input model, got {A.shape}, {B.shape}")
    if not (np.isfinite(h_s) and h_s > 0 and np.isfinite(q_scale) and q_scale > 0):
        raise ValueError("the filter needs a step > 0 and a process-noise scale > 0")
    W = derivative_map(A)
    dyn = list(DYNAMIC_ROWS)
    F = np.vstack([W, A[dyn] @ W])
    G = np.vstack([np.zeros((N_X, 2)), B[dyn]])
    Qc = np.zeros((N_XI, N_XI))
    Qc[N_X:, N_X:] = np.diag((q_scale * np.asarray(PROCESS_STD)) ** 2)
    n = N_XI
    # Van Loan: Fd, Gd and the process noise over one step from one exponential each
    M = np.zeros((n + 2, n + 2))
    M[:n, :n], M[:n, n:] = F, G
    E = expm(M * h_s)
    Fd, Gd = E[:n, :n], E[:n, n:]
    V = np.zeros((2 * n, 2 * n))
    V[:n, :n], V[:n, n:], V[n:, n:] = -F, Qc, F.T
    EV = expm(V * h_s)
    Qd = EV[n:, n:].T @ EV[:n, n:]
    Qd = 0.5 * (Qd + Qd.T)
    H = np.vstack([np.hstack([np.eye(N_X), np.zeros((N_X, N_XI - N_X))]),
                   W[list(derivative_channels)]])
    noise = np.maximum(np.asarray(noise, float), MIN_NOISE)
    if noise.shape != (H.shape[0],) or not np.all(np.isfinite(noise)):
        raise ValueError(f"need {H.shape[0]} finite noise figures, got {noise.shape}")
    R = np.diag(noise ** 2)
    try:
        P = solve_discrete_are(Fd.T, H.T, Qd, R)  # the a-priori covariance
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"no steady-state filter for this model and noise: {exc}") from None
    S = H @ P @ H.T + R
    L = np.linalg.solve(S, H @ P).T
    if not np.all(np.isfinite(L)) or np.max(np.abs(np.linalg.eigvals(
            (np.eye(n) - L @ H) @ Fd))) >= 1.0:
        raise ValueError("the filter's error dynamics are not stable")
    return FilterDesign(Fd, Gd, L, H, W, tuple(derivative_channels), noise, h_s, Qd, R, P)


class HoldEstimator:
    """The filter in use. It starts from the mean of :data:`INIT_MEAN_SAMPLES` readings with
    a gain designed from their noise, converges with the time-varying (Kalman) gain while it
    collects :data:`NOISE_SAMPLES` readings, then designs the steady-state gain from their
    noise and gives the law's ``x'`` every step (None until then, or when it cannot: the
    caller keeps its own z). Pure: fed samples, no clock.

    Why converge before taking over: the velocity-form law has a neutral direction, so what
    the estimate still moves after the take-over moves the operating point for good (a
    start from a 0.5 s mean and a steady-state gain, whose slowest mode, the altitude, takes
    10 s, moved the dihedral 0.3 deg)."""

    def __init__(self, A, B, q_scale: float = 1.0, n_noise: int = NOISE_SAMPLES):
        self.A = np.asarray(A, float)
        self.B = np.asarray(B, float)
        self.q_scale = q_scale
        self.n_noise = n_noise
        self.design: FilterDesign | None = None
        self.failure: str | None = None
        self._rows: list[np.ndarray] = []
        self._channels: tuple[int, ...] | None = None
        self._xi: np.ndarray | None = None
        self._P: np.ndarray | None = None
        self._start_design: FilterDesign | None = None

    def update(self, x, x_dot, u_rate, missing_derivatives: int, h_s: float
               ) -> np.ndarray | None:
        """One Sensors sample (imperial: 7 states, 7 derivatives, the 2 design inputs' rates
        over the step that ended). Returns the filtered state's step over h (7: the law's
        ``x'``), or None while it starts, after a failed design (``failure`` says why) or
        for a non-finite sample (skipped: the filter keeps its state)."""
        channels = measured_channels(missing_derivatives)
        if channels != self._channels:  # another sensor set: start over
            self.reset()
            self._channels = channels
        y = np.concatenate([np.asarray(x, float), np.asarray(x_dot, float)[list(channels)]])
        v = np.asarray(u_rate, float)
        if self.failure is not None or not (np.all(np.isfinite(y)) and np.all(np.isfinite(v))):
            return None
        if self._xi is None:  # the start: a mean of a few readings, a gain from their noise
            self._rows.append(y)
            if len(self._rows) < INIT_MEAN_SAMPLES:
                return None
            ys = np.array(self._rows)
            self._start_design = self._design(ys, channels, h_s)
            if self._start_design is None:
                return None
            self._xi = np.concatenate([ys.mean(axis=0)[:N_X], [
                ys[:, N_X + channels.index(k)].mean() if k in channels else 0.0
                for k in DYNAMIC_ROWS]])
            self._P = START_COVARIANCE * self._start_design.P
            return None
        if self.design is None:  # converging (time-varying gain) while the noise is learnt
            self._rows.append(y)
            self._xi, self._P = _kalman_step(self._start_design, self._xi, self._P, y, v)
            if len(self._rows) >= self.n_noise:
                self.design = self._design(np.array(self._rows), channels, h_s)
                self._rows = []
            return None
        d = self.design
        post = _correct(d, _predict(d, self._xi, v), d.L, y)  # the steady-state gain
        if not np.all(np.isfinite(post)):
            self.reset()
            return None
        step = (post[:N_X] - self._xi[:N_X]) / h_s
        self._xi = post
        return step

    def _design(self, ys: np.ndarray, channels: tuple[int, ...], h_s: float):
        try:
            return design(self.A, self.B, noise_std(ys), channels, h_s, self.q_scale)
        except ValueError as exc:
            self.failure = str(exc)
            return None

    def noise_summary(self) -> str:
        """The noise the filter was designed for, in SI (what a ground station is told)."""
        d = self.design
        if d is None:
            return "not designed"
        rows = [(k, False, d.noise_std[k]) for k in SUMMARY_STATES] + [
            (k, True, std) for k, std in zip(d.derivative_channels, d.noise_std[N_X:],
                                             strict=True)]
        parts = []
        for k, derivative, std in rows:
            value, unit = state_in_si(k, std, derivative)
            if unit.startswith("rad"):  # attitude and gyro noise read best in milli-units
                value, unit = 1e3 * value, "m" + unit
            prime = "'" if derivative else ""
            parts.append(f"{_SYMBOLS[k]}{prime} {value:.3g} {unit}")
        return "sensor noise " + ", ".join(parts)

    @property
    def airspeed_ft_s(self) -> float | None:
        """The filtered airspeed (None before the filter runs)."""
        return None if self._xi is None else float(self._xi[0])

    @property
    def running(self) -> bool:
        """It gives the law's z (started, converged, designed)."""
        return self.design is not None and self._xi is not None

    def reset(self) -> None:
        """Start again from the next readings (re-engage; another sensor set)."""
        self._xi = self._P = self._start_design = self.design = None
        self._rows = []
        self.failure = None


def _kalman_step(d: FilterDesign, xi, P, y, v):
    """One step of the time-varying filter: predict, then correct with the Kalman gain."""
    P_prior = d.Fd @ P @ d.Fd.T + d.Qd
    S = d.H @ P_prior @ d.H.T + d.R
    K = np.linalg.solve(S, d.H @ P_prior).T
    P_post = P_prior - K @ d.H @ P_prior
    return _correct(d, _predict(d, xi, v), K, y), 0.5 * (P_post + P_post.T)


def _predict(d: FilterDesign, xi, v):
    """The model's step: ``xi- = Fd xi + Gd v``."""
    return d.Fd @ xi + d.Gd @ v


def _correct(d: FilterDesign, prior, gain, y):
    """The measurement's correction: ``xi+ = xi- + gain (y - H xi-)``."""
    return prior + gain @ (y - d.H @ prior)
