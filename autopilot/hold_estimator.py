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

Discrete at the control step h (Van Loan), steady-state gain from the filtering Riccati
equation; one predict-correct per Sensors sample, and the law's z is the filtered state's
step, not the model's derivative ``W xi``:

    xi- = Fd xi + Gd v,   xi+ = xi- + L (y - H xi-),   z = [(x+ - x) / h; V_hat - V_ref],

so that the law's integral is ``-K x_hat``: bounded by the filter's error. (``W xi`` would
integrate the corrections ``L (y - H xi-)`` too, white noise again, and the velocity-form law
has a neutral direction, a family of trims at one airspeed, along which integrated noise
walks without bound: that is the wander above.) The filter takes over after
:data:`NOISE_SAMPLES` readings, run through them so that it starts converged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, solve_discrete_are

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
    return FilterDesign(Fd, Gd, L, H, W, tuple(derivative_channels), noise, h_s)


class HoldEstimator:
    """The filter in use: collects :data:`NOISE_SAMPLES` readings, designs itself from their
    noise, then gives ``z``'s derivative part every step (None until then, or when it
    cannot: the caller keeps its own z). Pure: fed samples, no clock."""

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

    def _reading(self, x, x_dot, channels) -> np.ndarray:
        return np.concatenate([np.asarray(x, float), np.asarray(x_dot, float)[list(channels)]])

    def update(self, x, x_dot, u_rate, missing_derivatives: int, h_s: float
               ) -> np.ndarray | None:
        """One Sensors sample (imperial: 7 states, 7 derivatives, the 2 design inputs' rates
        over the step that ended). Returns the filtered state's step over h (7: the law's
        ``x'``), or None while it learns the noise or restarts, after a failed design
        (``failure`` says why) or for a non-finite sample (skipped: the filter keeps its
        state)."""
        channels = measured_channels(missing_derivatives)
        if channels != self._channels:  # another sensor set: start over
            self._channels, self._rows, self.design, self._xi = channels, [], None, None
            self.failure = None
        y = self._reading(x, x_dot, channels)
        v = np.asarray(u_rate, float)
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(v))):
            return None
        if self.design is None:
            if self.failure is not None:
                return None
            self._rows.append((y, v))
            if len(self._rows) < self.n_noise:
                return None
            ys = np.array([r[0] for r in self._rows])
            try:
                self.design = design(self.A, self.B, noise_std(ys), channels, h_s, self.q_scale)
            except ValueError as exc:
                self.failure = str(exc)
                return None
            self._replay(channels, self._rows)
            return None
        if self._xi is None:  # after a reset: start again from a few readings' mean
            self._rows.append((y, v))
            if len(self._rows) >= INIT_MEAN_SAMPLES:
                self._replay(channels, self._rows)
            return None
        d = self.design
        post = self._correct(d, self._xi, y, v)
        if not np.all(np.isfinite(post)):
            self._xi = None
            return None
        step = (post[:N_X] - self._xi[:N_X]) / h_s
        self._xi = post
        return step

    def _replay(self, channels: tuple[int, ...], rows: list) -> None:
        """Start converged: from the mean of the first readings, then through all of them
        (a start from one reading would move the operating point by K times its noise for
        good: the velocity-form law has a neutral direction, ``controller.py``)."""
        ys = np.array([r[0] for r in rows])
        xi = self._start(ys[:INIT_MEAN_SAMPLES].mean(axis=0), channels)
        for y_j, v_j in rows[1:]:
            xi = self._correct(self.design, xi, y_j, v_j)
        self._xi = xi
        self._rows = []

    @staticmethod
    def _start(y: np.ndarray, channels: tuple[int, ...]) -> np.ndarray:
        """xi from a reading: the states, and d from the measured derivatives (else 0)."""
        return np.concatenate([y[:N_X], [y[N_X + channels.index(k)] if k in channels else 0.0
                                         for k in DYNAMIC_ROWS]])

    @staticmethod
    def _correct(d: FilterDesign, xi: np.ndarray, y: np.ndarray, v: np.ndarray) -> np.ndarray:
        prior = d.Fd @ xi + d.Gd @ v
        return prior + d.L @ (y - d.H @ prior)

    @property
    def airspeed_ft_s(self) -> float | None:
        """The filtered airspeed (None before the filter runs)."""
        return None if self._xi is None else float(self._xi[0])

    @property
    def running(self) -> bool:
        return self._xi is not None

    def reset(self) -> None:
        """Forget the state (re-engage): the next sample starts it again; the design, made
        from the sensors' noise, is kept."""
        self._xi = None
