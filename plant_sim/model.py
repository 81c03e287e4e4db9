"""Nonlinear longitudinal dynamics of the three-wing VFA: X' = f(X, U).

Seed paper eq. (1), with the corrections of the reference model (Gibson,
Annaswamy and Lavretsky 2011; sim-vfa). States and inputs are ordered as
``params.STATE_NAMES`` / ``params.INPUT_NAMES``:

    X = [V, alpha, h, theta, q, eta, eta_dot],  U = [T, delta_ac, delta_ao, delta_ec, delta_eo]

Equations (gamma = theta - alpha, m = 3 m*)::

    V'       = (T cos(alpha) - D)/m - g sin(gamma)
    alpha'   = -(T sin(alpha) + L)/(m V) + q + g cos(gamma)/V     # the paper prints g cos(gamma/V)
    h'       = V sin(gamma)
    theta'   = q
    q'       = (M - 2 c2 sin(eta) cos(eta) eta_dot q) / (c1 + c2 sin(eta)^2)
    eta''    = (H - kappa_c eta_dot - kappa_k eta + d1 - d2) / d3

with c1 = 3 Iyy*, c2 = 2 Izz* - 2 Iyy* + m* s^2/6 and

    d1 = (s/2) m* [(V' sin(alpha) + V cos(alpha) alpha') cos(eta)
                   - V sin(alpha) sin(eta) eta_dot - (2s/3) cos(eta) sin(eta) eta_dot^2]
    d2 = (Iyy* - Izz* - m* s^2/12) sin(eta) cos(eta) q^2 - (s/2) m* cos(eta) V cos(alpha) q
    d3 = Ix3x3* + m* (s^2/4 + (s^2/6) cos(eta)^2)      # sim-vfa: cos(eta^2)

d1 needs V' and alpha', so those rows come first.

Aerodynamics per panel i (1, 3 outer; 2 centre). With
w = V sin(alpha) + (s/3) eta_dot cos(eta) the local velocities are
centre (V cos(alpha) + (s/3) q sin(eta), 0, w) and outer
(V cos(alpha) - (s/6) q sin(eta), w sin(eta), w cos(eta) - (s/2) eta_dot),
panel 1 mirroring panel 3. Each panel's wind-frame force [-D_i, 0, -(L_i + Lt_i)]
is taken to its body frame with H_BW(alpha_i, beta_i) (Gibson eq. 13), to the
CG frame by a rotation about x by +-eta, summed, and taken back to the CG wind
axes: L = -W_z, D = -W_x. By the left/right symmetry only the x and z body
components enter the longitudinal equations; they are all that is computed.
(sim-vfa's H_BW has a 1 in its (2,3) entry; it enters only the lateral force
and cancels between panels 1 and 3 in everything longitudinal.)

The right-hand side is scalar code compiled by numba: it runs four times per
RK4 step, and the interpreted version was the plant's bottleneck (66x real
time; see ``bench/bench_plant.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plant_sim.atmosphere import density_fast
from plant_sim.params import DEFAULT_PARAMS, N_INPUTS, N_STATES, Variant, VfaParameters

# Index of each derived constant in the packed array the compiled code reads.
(_G, _MSTAR, _M, _IXX, _IYY, _IZZ, _S, _C, _AREA, _TAREA, _BOOM, _CLA, _CLD, _CM0, _CMD,
 _CMA, _CD0, _KD, _KK, _KC, _C1, _C2, _D2C, _GEOM, _DRAG_FS, _TAIL_DRAG, _RHO) = range(27)
N_CONSTANTS = 27


def pack_constants(p: VfaParameters) -> np.ndarray:
    """Derived constants of a parameter set as the float64 array the compiled RHS reads.

    Flags are stored as 0.0/1.0; ``rho`` is NaN when the standard atmosphere is used.
    """
    m_star = p.panel_mass_slug
    iyy = p.iyy_over_m_ft2 * m_star
    izz = p.izz_over_m_ft2 * m_star
    s = p.span_ft
    c = np.empty(N_CONSTANTS)
    c[_G] = p.g_ft_s2
    c[_MSTAR] = m_star
    c[_M] = p.mass_slug
    c[_IXX] = p.ixx_over_m_ft2 * m_star
    c[_IYY] = iyy
    c[_IZZ] = izz
    c[_S] = s
    c[_C] = p.chord_ft
    c[_AREA] = p.span_ft * p.chord_ft
    c[_TAREA] = p.tail_span_ft * p.tail_chord_ft
    c[_BOOM] = p.boom_ft
    c[_CLA] = p.cl_alpha_per_rad
    c[_CLD] = p.cl_delta_per_rad
    c[_CM0] = p.cm_0
    c[_CMD] = p.cm_delta_per_rad
    c[_CMA] = p.cm_alpha_per_rad
    c[_CD0] = p.cd_0
    c[_KD] = p.kappa_d
    c[_KK] = p.kappa_k_ftlbf_rad
    c[_KC] = p.kappa_c_ftlbfs_rad
    c[_C1] = 3.0 * iyy
    c[_C2] = 2.0 * izz - 2.0 * iyy + m_star * s**2 / 6.0
    c[_D2C] = iyy - izz - m_star * s**2 / 12.0
    c[_GEOM] = 1.0 if p.variant is Variant.GEOMETRIC else 0.0
    c[_DRAG_FS] = 1.0 if p.drag_freestream_qbar else 0.0
    c[_TAIL_DRAG] = 1.0 if p.tail_drag else 0.0
    c[_RHO] = math.nan if p.rho_slug_ft3 is None else p.rho_slug_ft3
    c.setflags(write=False)
    return c


_PACK_CACHE: dict[int, tuple[VfaParameters, np.ndarray]] = {}


def constants_for(p: VfaParameters) -> np.ndarray:
    """Cached ``pack_constants(p)`` (parameter sets are frozen)."""
    hit = _PACK_CACHE.get(id(p))
    if hit is None or hit[0] is not p:
        hit = (p, pack_constants(p))
        _PACK_CACHE[id(p)] = hit
    return hit[1]


@njit(cache=True)
def _panel_force(c, qbar_i, qbar_drag, alpha_i, cos_b, sin_b, delta_w, delta_t):
    """Body-frame (x, y, z) force of one panel, wing + tail, and its tail-only z force.

    F = H_BW(alpha_i, beta_i) [-D, 0, -(L_w + L_t)] (Gibson eqs. 13, 38-41).
    """
    cl_w = c[_CLA] * alpha_i + c[_CLD] * delta_w
    lift = qbar_i * c[_AREA] * cl_w
    cl_t = c[_CLA] * (alpha_i + delta_t)
    lift_t = qbar_i * c[_TAREA] * cl_t
    drag = qbar_drag * c[_AREA] * (c[_CD0] + c[_KD] * cl_w * cl_w)
    if c[_TAIL_DRAG] != 0.0:
        drag += qbar_i * c[_TAREA] * (c[_CD0] + c[_KD] * cl_t * cl_t)
    ca = math.cos(alpha_i)
    sa = math.sin(alpha_i)
    total_lift = lift + lift_t
    fx = -ca * cos_b * drag + sa * total_lift
    fy = -sin_b * drag
    fz = -sa * cos_b * drag - ca * total_lift
    return fx, fy, fz, -ca * lift_t


@njit(cache=True)
def rhs_into(c, x, u, out):
    """X' = f(X, U) written into ``out`` (all float64 arrays; see module docstring)."""
    V, alpha, h, theta, q, eta, eta_dot = x[0], x[1], x[2], x[3], x[4], x[5], x[6]
    d_ac, d_ao, d_ec, d_eo = u[1], u[2], u[3], u[4]
    rho = c[_RHO]
    if math.isnan(rho):
        rho = density_fast(h)
    s = c[_S]
    ca = math.cos(alpha)
    sa = math.sin(alpha)
    ce = math.cos(eta)
    se = math.sin(eta)
    qbar = 0.5 * rho * V * V

    w = V * sa + (s / 3.0) * eta_dot * ce
    # Outer panel 3 (panel 1 mirrors it: same alpha, opposite beta).
    vx3 = V * ca - (s / 6.0) * q * se
    vy3 = w * se
    vz3 = w * ce - 0.5 * s * eta_dot
    vxz3_sq = vx3 * vx3 + vz3 * vz3
    v3_sq = vxz3_sq + vy3 * vy3
    v3 = math.sqrt(v3_sq)
    alpha3 = math.atan2(vz3, vx3)
    qbar3 = 0.5 * rho * v3_sq
    # Centre panel 2 (no sideslip).
    vx2 = V * ca + (s / 3.0) * q * se
    alpha2 = math.atan2(w, vx2)
    qbar2 = 0.5 * rho * (vx2 * vx2 + w * w)

    freestream = c[_DRAG_FS] != 0.0
    fx3, fy3, fz3, ftz3 = _panel_force(c, qbar3, qbar if freestream else qbar3, alpha3,
                                       math.sqrt(vxz3_sq) / v3, vy3 / v3, d_ao, d_eo)
    fx2, _, fz2, ftz2 = _panel_force(c, qbar2, qbar if freestream else qbar2, alpha2,
                                     1.0, 0.0, d_ac, d_ec)

    # CG frame: rotx(+eta) for panel 1, rotx(-eta) for panel 3; their z parts are equal.
    px = fx2 + 2.0 * fx3
    pz = fz2 + 2.0 * (se * fy3 + ce * fz3)
    drag_total = -(ca * px + sa * pz)
    lift_total = sa * px - ca * pz

    geometric = c[_GEOM] != 0.0
    if geometric:
        l1 = (s / 6.0) * se
    else:
        l1 = 0.5 * s - (s / 3.0) * se  # sim-vfa quirk, kept to match the published data
    l2 = (s / 3.0) * se
    cmac = c[_C] * c[_AREA]
    moment2 = qbar2 * cmac * (c[_CM0] + c[_CMD] * d_ac + c[_CMA] * alpha2) + c[_BOOM] * ftz2
    moment3 = (qbar3 * cmac * (c[_CM0] + c[_CMD] * d_ao + c[_CMA] * alpha3)
               + c[_BOOM] * ce * ftz3)
    moment = moment2 + 2.0 * moment3 - 2.0 * l1 * fx3 + l2 * fx2

    g = c[_G]
    m = c[_M]
    gamma = theta - alpha
    v_dot = (u[0] * ca - drag_total) / m - g * math.sin(gamma)
    alpha_dot = -(u[0] * sa + lift_total) / (m * V) + q + g * math.cos(gamma) / V
    c2 = c[_C2]
    q_dot = (moment - 2.0 * c2 * se * ce * eta_dot * q) / (c[_C1] + c2 * se * se)

    m_star = c[_MSTAR]
    hinge = -0.5 * s * (fz3 + m_star * g * ce * math.cos(theta))
    d1 = 0.5 * s * m_star * (
        (v_dot * sa + V * ca * alpha_dot) * ce - V * sa * se * eta_dot
        - (2.0 * s / 3.0) * ce * se * eta_dot * eta_dot
    )
    d2 = c[_D2C] * se * ce * q * q - 0.5 * s * m_star * ce * V * ca * q
    cos_term = ce * ce if geometric else math.cos(eta * eta)  # sim-vfa quirk: cos(eta^2)
    d3 = c[_IXX] + m_star * (s * s / 4.0 + (s * s / 6.0) * cos_term)

    out[0] = v_dot
    out[1] = alpha_dot
    out[2] = V * math.sin(gamma)
    out[3] = q
    out[4] = q_dot
    out[5] = eta_dot
    out[6] = (hinge - c[_KK] * eta - c[_KC] * eta_dot + d1 - d2) / d3


def state_derivative(x, u, params: VfaParameters = DEFAULT_PARAMS) -> np.ndarray:
    """X' = f(X, U) (seed paper eq. (1), corrected).

    Parameters
    ----------
    x : array_like, shape (7,)
        [V ft/s, alpha rad, h ft, theta rad, q rad/s, eta rad, eta_dot rad/s].
    u : array_like, shape (5,)
        [T lbf, delta_ac, delta_ao, delta_ec, delta_eo rad].
    """
    xa = np.asarray(x, dtype=np.float64)
    ua = np.asarray(u, dtype=np.float64)
    if xa.shape != (N_STATES,) or ua.shape != (N_INPUTS,):
        raise ValueError(f"state needs shape ({N_STATES},) and input ({N_INPUTS},), "
                         f"got {xa.shape} and {ua.shape}")
    out = np.empty(N_STATES)
    rhs_into(constants_for(params), np.ascontiguousarray(xa), np.ascontiguousarray(ua), out)
    return out


def dynamics(t: float, x, u, params: VfaParameters = DEFAULT_PARAMS) -> np.ndarray:
    """``solve_ivp``-shaped right-hand side ``f(t, x, u, params)``; time-invariant."""
    del t
    return state_derivative(x, u, params)
