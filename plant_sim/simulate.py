"""Fixed-step simulation cores: the nonlinear plant and its linear-plant mode.

Both advance plant + actuators under a zero-order-hold command and expose the
same interface (``set_command``, ``advance(duration_s)``, ``x``, ``x_dot``,
``t_s``, actuator ``u``/``u_rate``), so a service can switch between them.

Nonlinear: classical RK4 at a fixed physics step (default 2.5 ms; compiled by numba) with the
actuator ramp of each step evaluated at the RK4 stage times. At the default
step over a 60 s exploration-like trajectory the state agrees with DOP853 at
rtol 1e-12 to about 1e-7 of each state's own scale (``bench/bench_plant.py`` measures it).

Linear: x' = A (x - x0) + B (u - u0), discretized exactly for inputs that are
linear over each step (first-order hold, which the rate-limited actuator
produces) via one matrix exponential,

    expm([[A, B, 0], [0, 0, I/h], [0, 0, 0]] h) = [[Ad, G0, G1], ...]
    dx_{k+1} = Ad dx_k + G0 du_k + G1 (du_{k+1} - du_k),

so linear results are reproduced to round-off.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.linalg import expm

from plant_sim.actuators import Actuators, actuator_step
from plant_sim.model import constants_for, rhs_into
from plant_sim.params import DEFAULT_PARAMS, N_INPUTS, N_STATES, VfaParameters

DEFAULT_PHYSICS_STEP_S = 0.0025


def _steps_for(duration_s: float, dt: float) -> int:
    n = round(duration_s / dt)
    if n < 1 or not math.isclose(n * dt, duration_s, rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(
            f"duration {duration_s} s is not a whole number of physics steps of {dt} s")
    return n


@njit(cache=True)
def rk4_advance(c, x_ref, dx, pos, cmd, rate_limit, h, n, rate, ramp, sub):
    """``n`` RK4 steps of plant + actuators under a held command; updates dx, pos, rate.

    The state is ``x = x_ref + dx`` and RK4 integrates the deviation ``dx`` (the
    right-hand side is evaluated at ``x_ref + dx``). Why: near the trim an RK4 increment
    (h V' ~ 1e-9 ft/s under learning excitation) added to V = 68 ft/s keeps only a few
    digits, and those rounding errors accumulate as a random walk that is not in the
    state derivative; on deviations they stay relative to the deviation itself. The
    learning data (Algorithm 2's 228 columns, condition ~2e9) need that accuracy.

    If ``sub`` has ``n`` rows, row j receives the state (7) and its derivative
    (7) at the end of physics step j (the sub-samples of a ``SensorBurst``).
    Returns False if the state became non-finite.

    Each step: actuator (start, end) from ``actuator_step``, then classical RK4
    with the input at start, midpoint and end of the step.
    """
    m = pos.shape[0]
    u0 = np.empty(m)
    u1 = np.empty(m)
    um = np.empty(m)
    k1 = np.empty(7)
    k2 = np.empty(7)
    k3 = np.empty(7)
    k4 = np.empty(7)
    xt = np.empty(7)
    record = sub.shape[0] == n
    for j in range(n):
        actuator_step(pos, cmd, rate_limit, h, u0, u1, rate, ramp)
        for i in range(m):
            um[i] = 0.5 * (u0[i] + u1[i])
        for i in range(7):
            xt[i] = x_ref[i] + dx[i]
        rhs_into(c, xt, u0, k1)
        for i in range(7):
            xt[i] = x_ref[i] + (dx[i] + 0.5 * h * k1[i])
        rhs_into(c, xt, um, k2)
        for i in range(7):
            xt[i] = x_ref[i] + (dx[i] + 0.5 * h * k2[i])
        rhs_into(c, xt, um, k3)
        for i in range(7):
            xt[i] = x_ref[i] + (dx[i] + h * k3[i])
        rhs_into(c, xt, u1, k4)
        for i in range(7):
            dx[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if record:
            for i in range(7):
                xt[i] = x_ref[i] + dx[i]
            rhs_into(c, xt, u1, k4)
            for i in range(7):
                sub[j, i] = xt[i]
                sub[j, 7 + i] = k4[i]
    for i in range(7):
        if not math.isfinite(dx[i]):
            return False
    return True


class NonlinearPlant:
    """The nonlinear VFA with actuators, integrated by fixed-step RK4."""

    def __init__(self, x0, u0, params: VfaParameters = DEFAULT_PARAMS,
                 physics_step_s: float = DEFAULT_PHYSICS_STEP_S,
                 command_ramp_s: float | None = None) -> None:
        if not (math.isfinite(physics_step_s) and 0 < physics_step_s <= 0.05):
            raise ValueError(f"physics step must be in (0, 0.05] s, got {physics_step_s}")
        x = np.asarray(x0, dtype=np.float64)
        if x.shape != (N_STATES,) or not np.all(np.isfinite(x)):
            raise ValueError(f"initial state must be {N_STATES} finite values")
        self.params = params
        self.dt = float(physics_step_s)
        self._c = constants_for(params)
        self._x_ref = x.copy()
        """Reference of the deviation coordinates (the initial state, usually a trim)."""
        self._dx = np.zeros(N_STATES)
        self._x_dot: np.ndarray | None = None
        self.actuators = Actuators(params.actuators, u0, command_ramp_s)
        self.t_s = 0.0
        self.steps = 0
        self.record_substeps = False
        """When True, ``advance`` leaves the physics sub-steps in ``substeps``."""
        self.substeps = np.empty((0, 14))
        """Rows [x (7), x_dot (7)] at the end of each physics step of the last ``advance``."""

    # -- interface shared with LinearPlant -------------------------------------------------
    def set_command(self, u_cmd) -> bool:
        """Latch an actuator command (ZOH); non-finite commands are refused and counted."""
        return self.actuators.set_command(u_cmd)

    def advance(self, duration_s: float) -> None:
        """Integrate over ``duration_s`` (a whole number of physics steps).

        Raises ``FloatingPointError`` (state kept as before the call) if the
        state becomes non-finite, e.g. the aircraft left the atmosphere table.
        """
        n = _steps_for(duration_s, self.dt)
        a = self.actuators
        dx = self._dx.copy()
        pos = a.position.copy()
        rate = a.rate.copy()
        sub = np.empty((n if self.record_substeps else 0, 14))
        if not rk4_advance(self._c, self._x_ref, dx, pos, a.command, a.slew, self.dt, n, rate,
                           a.ramp_s is not None, sub):
            raise FloatingPointError(
                f"plant state became non-finite within {duration_s} s after t = {self.t_s:.3f} s")
        self._dx = dx
        self._x_dot = None
        a.position[:] = pos
        a.rate[:] = rate
        self.substeps = sub
        self.steps += n
        self.t_s = self.steps * self.dt

    @property
    def x(self) -> np.ndarray:
        """State [V, alpha, h, theta, q, eta, eta_dot] (imperial)."""
        return self._x_ref + self._dx

    @property
    def x_dot(self) -> np.ndarray:
        """X' at the current state and actuator positions (what an ideal IMU would give).

        Evaluated once per ``advance`` (sensors and ground truth both read it)."""
        if self._x_dot is None:
            self._x_dot = np.empty(N_STATES)
            rhs_into(self._c, self.x, self.actuators.position, self._x_dot)
        return self._x_dot.copy()

    @property
    def u(self) -> np.ndarray:
        """Actuator positions [T, delta_ac, delta_ao, delta_ec, delta_eo]."""
        return self.actuators.position.copy()

    @property
    def u_rate(self) -> np.ndarray:
        """Actuator rates over the last physics step."""
        return self.actuators.rate.copy()


class LinearPlant:
    """x' = A (x - x0) + B (u - u0), exact for piecewise-linear actuator motion."""

    def __init__(self, a, b, x0, u0, params: VfaParameters = DEFAULT_PARAMS,
                 physics_step_s: float = DEFAULT_PHYSICS_STEP_S,
                 command_ramp_s: float | None = None) -> None:
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        n, m = b.shape
        if a.shape != (n, n) or n != N_STATES or m != N_INPUTS:
            raise ValueError(f"linear plant needs A {N_STATES}x{N_STATES} and B "
                             f"{N_STATES}x{N_INPUTS}, got {a.shape} and {b.shape}")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise ValueError("linear plant matrices must be finite")
        self.A, self.B = a, b
        self.x0 = np.asarray(x0, dtype=float).copy()
        self.u0 = np.asarray(u0, dtype=float).copy()
        self.params = params
        self.dt = float(physics_step_s)
        h = self.dt
        big = np.zeros((n + 2 * m, n + 2 * m))
        big[:n, :n] = a
        big[:n, n:n + m] = b
        big[n:n + m, n + m:] = np.eye(m) / h
        e = expm(big * h)
        self._ad = e[:n, :n]
        self._g0 = e[:n, n:n + m]
        self._g1 = e[:n, n + m:]
        self._dx = np.zeros(n)
        self.actuators = Actuators(params.actuators, self.u0, command_ramp_s)
        self.t_s = 0.0
        self.steps = 0
        self.record_substeps = False
        self.substeps = np.empty((0, 14))

    @classmethod
    def from_design(cls, dm, params: VfaParameters = DEFAULT_PARAMS,
                    physics_step_s: float = DEFAULT_PHYSICS_STEP_S,
                    command_ramp_s: float | None = None) -> LinearPlant:
        """The linear plant of a ``linearize.DesignModel`` (its full 7-state matrices)."""
        return cls(dm.A_full, dm.B_full, dm.x_trim, dm.u_trim, params, physics_step_s,
                   command_ramp_s)

    def set_command(self, u_cmd) -> bool:
        return self.actuators.set_command(u_cmd)

    def advance(self, duration_s: float) -> None:
        n = _steps_for(duration_s, self.dt)
        dx = self._dx
        sub = np.empty((n if self.record_substeps else 0, 14))
        for j in range(n):
            u0, u1 = self.actuators.advance(self.dt)
            du0 = u0 - self.u0
            du1 = u1 - self.u0
            dx = self._ad @ dx + self._g0 @ du0 + self._g1 @ (du1 - du0)
            if sub.shape[0]:
                sub[j, :7] = self.x0 + dx
                sub[j, 7:] = self.A @ dx + self.B @ du1
            self.steps += 1
        self._dx = dx
        self.substeps = sub
        self.t_s = self.steps * self.dt

    @property
    def x(self) -> np.ndarray:
        return self.x0 + self._dx

    @property
    def x_dot(self) -> np.ndarray:
        return self.A @ self._dx + self.B @ (self.u - self.u0)

    @property
    def u(self) -> np.ndarray:
        return self.actuators.position.copy()

    @property
    def u_rate(self) -> np.ndarray:
        return self.actuators.rate.copy()
