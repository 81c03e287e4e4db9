"""Learning episodes on the NONLINEAR VFA (test helper): fixed-step RK4 on plant_sim's model.

The plant starts at the eta = 5 deg trim; only the design inputs (delta_ao, delta_ec) move,
as actuator positions integrated from ``v`` (``u' = v``); thrust and the other surfaces stay at
trim. Samples are taken every RK4 step ``h`` (1 ms): ``z = [x_p'; e]`` with the EXACT state
derivative from ``state_derivative`` (Algorithm 1), or ``z_bar`` from the filter states and
``V`` (Algorithm 2). The learning input is ``v = -K0 z + e(t)``.
"""

from __future__ import annotations

import numpy as np

from autopilot.learning.excitation import SumOfSines

DESIGN_STATES = [0, 1, 3, 4, 5, 6]
DESIGN_INPUTS = [2, 3]
SUBSTEPS = 2


def _model():
    from plant_sim.model import state_derivative
    from plant_sim.trim import trim_at

    return state_derivative, trim_at


def run_algorithm1(K0, excitation: SumOfSines, duration_s: float, eta_rad: float,
                   step_s: float = 1e-3):
    """Samples ``(t, Z, V)`` of one Algorithm 1 episode from the trim."""
    f, trim_at = _model()
    trim = trim_at(eta_rad)
    u_full = np.array(trim.u, float)
    K0 = np.asarray(K0, float)

    x_trim = np.array(trim.x, float)
    u_trim = u_full[DESIGN_INPUTS].copy()

    def rhs(t, s):  # s = deviation from trim: [dx (7), du (2)]
        u_full[DESIGN_INPUTS] = u_trim + s[7:9]
        xd = f(x_trim + s[:7], u_full)
        z = np.append(xd[DESIGN_STATES], s[0])
        v = -K0 @ z + excitation(t)
        return np.concatenate([xd, v]), z, v

    return _rk4(rhs, np.zeros(9), duration_s, step_s)


def run_algorithm2(K_bar0, excitation: SumOfSines, duration_s: float, eta_rad: float, Af, b,
                   step_s: float = 1e-3, steady_filters: bool = True):
    """Samples ``(t, Z_bar, V)`` of one Algorithm 2 episode: only V and the actuators are used."""
    f, trim_at = _model()
    trim = trim_at(eta_rad)
    u_full = np.array(trim.u, float)
    v_cmd = float(trim.x[0])
    K_bar0 = np.asarray(K_bar0, float)
    n = Af.shape[0]

    x_trim = np.array(trim.x, float)
    u_trim = u_full[DESIGN_INPUTS].copy()
    ss = -np.linalg.solve(Af, b)  # filter steady state per unit input
    # Filters run on deviations (their response to the constant trim part is the steady
    # state ss * trim, whose derivative is zero); a cold start adds back -ss * trim.
    zu_off = np.zeros(2 * n) if steady_filters else -np.outer(u_trim, ss).ravel()
    zy_off = np.zeros(n) if steady_filters else -ss * v_cmd

    def rhs(t, s):  # s = deviations: [dx (7), du (2), dzeta_u (2n), dzeta_y (n)]
        dx, du = s[:7], s[7:9]
        zu = s[9:9 + 2 * n].reshape(2, n)
        zy = s[9 + 2 * n:]
        u_full[DESIGN_INPUTS] = u_trim + du
        xd = f(x_trim + dx, u_full)
        dzu = zu @ Af.T + np.outer(du, b)
        dzy = Af @ zy + b * dx[0]
        z_bar = np.concatenate([dzu.ravel(), dzy, [dx[0]]])
        v = -K_bar0 @ z_bar + excitation(t)
        return np.concatenate([xd, v, dzu.ravel(), dzy]), z_bar, v

    s0 = np.concatenate([np.zeros(9), zu_off, zy_off])
    return _rk4(rhs, s0, duration_s, step_s)


def _rk4(rhs, s0, duration_s, h, substeps=SUBSTEPS):
    """Classical RK4 with ``substeps`` steps per sample (the integrator's own error must stay
    below what is being measured: at one step per 1 ms sample it reaches 1e-4 in the gain)."""
    n_steps = int(round(duration_s / h))
    hs = h / substeps
    s = np.array(s0, float)
    t_arr = np.arange(n_steps + 1) * h
    Z = V = None
    for k in range(n_steps + 1):
        t = t_arr[k]
        k1, z, v = rhs(t, s)
        if Z is None:
            Z = np.empty((n_steps + 1, z.size))
            V = np.empty((n_steps + 1, v.size))
        Z[k], V[k] = z, v
        if k == n_steps:
            break
        for j in range(substeps):
            tj = t + j * hs
            if j:
                k1 = rhs(tj, s)[0]
            k2 = rhs(tj + hs / 2, s + hs / 2 * k1)[0]
            k3 = rhs(tj + hs / 2, s + hs / 2 * k2)[0]
            k4 = rhs(tj + hs, s + hs * k3)[0]
            s = s + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return t_arr, Z, V
