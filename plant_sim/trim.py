"""Trim of the VFA (the seed paper's and sim-vfa's procedure).

Paper procedure (``trim_at``): fix V = 68 ft/s, h = 40,000 ft, alpha = theta =
2.8 deg (gamma = 0), q = 0, eta = eta0, eta_dot = 0 and delta_ac = 0; solve
V' = alpha' = q' = eta'' = 0 for (T, delta_ao, delta_ec, delta_eo).

Alternative (``trim_free_alpha``): level flight (theta = alpha) with alpha
free and delta_ao fixed (0 by default); solve the same four rows for
(alpha, T, delta_ec, delta_eo).

Both use Newton's method on the four rows with a central-difference Jacobian
and a backtracking line search, polished to machine precision; a trim that
does not converge within ``max_iterations`` raises ``TrimError`` carrying its
residual rather than returning a wrong trim. A converged trim whose inputs lie
outside the actuator position limits (e.g. at 3 ft/s) is returned with
``within_limits = False``: the equations are solved, but no real aircraft could
hold it, and callers (the CLI, the plant service) say so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant_sim.model import state_derivative
from plant_sim.numdiff import jacobian
from plant_sim.params import DEFAULT_PARAMS, INPUT_NAMES, STATE_NAMES, VfaParameters

V_TRIM_FT_S = 68.0
H_TRIM_FT = 40_000.0
ALPHA_TRIM_RAD = math.radians(2.8)
ETA_RANGE_RAD = (0.0, math.radians(40.0))
"""Dihedral range over which trims are known to exist (seed paper Figs. 3-4)."""

_TRIM_ROWS = (0, 1, 4, 6)  # V', alpha', q', eta''
RESIDUAL_TOL = 1e-9


class TrimError(RuntimeError):
    """A trim that did not converge; ``residual`` is the max |row| reached."""

    def __init__(self, message: str, residual: float) -> None:
        super().__init__(f"{message} (residual {residual:.3e})")
        self.residual = residual


@dataclass(frozen=True)
class TrimPoint:
    """A trimmed flight condition: state ``x`` (7), input ``u`` (5) and max |X'| rows."""

    eta_rad: float
    x: np.ndarray
    u: np.ndarray
    residual: float
    iterations: int
    within_limits: bool

    def as_dict(self) -> dict:
        """JSON-friendly dict with the names of vfa-reference.json."""
        return {
            "eta_deg": math.degrees(self.eta_rad),
            "state": dict(zip(STATE_NAMES, map(float, self.x), strict=True)),
            "trim_inputs": dict(zip(INPUT_NAMES, map(float, self.u), strict=True)),
            "residual": self.residual,
            "iterations": self.iterations,
            "within_actuator_limits": self.within_limits,
        }


def check_eta(eta_rad: float) -> float:
    """Validate a dihedral angle against the trimmable range; return it as float."""
    eta = float(eta_rad)
    lo, hi = ETA_RANGE_RAD
    if not math.isfinite(eta):
        raise ValueError(f"dihedral must be finite, got {eta_rad}")
    if not lo - 1e-12 <= eta <= hi + 1e-12:
        raise ValueError(
            f"dihedral {math.degrees(eta):.3f} deg is outside the trimmable range "
            f"{math.degrees(lo):.0f}..{math.degrees(hi):.0f} deg"
        )
    return eta


def _newton(fun, z0: np.ndarray, scale: np.ndarray, max_iter: int = 50):
    """Damped Newton on ``fun(z) = 0`` (4 x 4); returns (z, residual, iterations)."""
    z = np.array(z0, dtype=float)
    r = fun(z)
    res = float(np.max(np.abs(r)))
    for it in range(1, max_iter + 1):
        jac = jacobian(fun, z, steps=1e-6 * scale)
        try:
            step = np.linalg.solve(jac, -r)
        except np.linalg.LinAlgError:
            return z, res, it
        lam = 1.0
        while lam > 1e-4:
            z_new = z + lam * step
            r_new = fun(z_new)
            res_new = float(np.max(np.abs(r_new)))
            if np.all(np.isfinite(r_new)) and res_new < res:
                break
            lam *= 0.5
        else:
            return z, res, it
        z, r, res = z_new, r_new, res_new
        if res < 1e-13 or np.max(np.abs(lam * step) / scale) < 1e-15:
            return z, res, it
    return z, res, max_iter


def _within_limits(u: np.ndarray, params: VfaParameters) -> bool:
    a = params.actuators
    return bool(np.all(u >= np.array(a.lower)) and np.all(u <= np.array(a.upper)))


def trim_at(eta_rad: float, params: VfaParameters = DEFAULT_PARAMS, *,
            v_ft_s: float = V_TRIM_FT_S, h_ft: float = H_TRIM_FT,
            alpha_rad: float = ALPHA_TRIM_RAD, max_iterations: int = 50) -> TrimPoint:
    """Trim by the paper's procedure (module docstring) at dihedral ``eta_rad``."""
    eta = check_eta(eta_rad)
    for name, val in (("airspeed", v_ft_s), ("altitude", h_ft), ("alpha", alpha_rad)):
        if not math.isfinite(val):
            raise ValueError(f"{name} must be finite, got {val}")
    if v_ft_s <= 0:
        raise ValueError(f"airspeed must be positive, got {v_ft_s}")
    x = np.array([v_ft_s, alpha_rad, h_ft, alpha_rad, 0.0, eta, 0.0])

    def rows(z):
        return state_derivative(x, [z[0], 0.0, z[1], z[2], z[3]], params)[list(_TRIM_ROWS)]

    z, res, its = _newton(rows, np.array([40.0, 0.02, 0.0, -0.05]),
                          np.array([40.0, 0.01, 0.01, 0.01]), max_iterations)
    if not res < RESIDUAL_TOL:
        raise TrimError(f"trim at eta = {math.degrees(eta):.3f} deg did not converge", res)
    u = np.array([z[0], 0.0, z[1], z[2], z[3]])
    return TrimPoint(eta, x, u, res, its, _within_limits(u, params))


def trim_free_alpha(eta_rad: float, params: VfaParameters = DEFAULT_PARAMS, *,
                    v_ft_s: float = V_TRIM_FT_S, h_ft: float = H_TRIM_FT,
                    delta_ao_rad: float = 0.0, max_iterations: int = 50) -> TrimPoint:
    """Level-flight trim with alpha free and delta_ao fixed (module docstring)."""
    eta = check_eta(eta_rad)
    if not (math.isfinite(v_ft_s) and v_ft_s > 0 and math.isfinite(h_ft)
            and math.isfinite(delta_ao_rad)):
        raise ValueError("airspeed, altitude and delta_ao must be finite (airspeed positive)")

    def rows(z):
        x = [v_ft_s, z[0], h_ft, z[0], 0.0, eta, 0.0]
        return state_derivative(x, [z[1], 0.0, delta_ao_rad, z[2], z[3]], params)[
            list(_TRIM_ROWS)]

    z, res, its = _newton(rows, np.array([ALPHA_TRIM_RAD, 40.0, 0.0, -0.05]),
                          np.array([0.01, 40.0, 0.01, 0.01]), max_iterations)
    if not res < RESIDUAL_TOL:
        raise TrimError(f"alpha-free trim at eta = {math.degrees(eta):.3f} deg did not converge",
                        res)
    x = np.array([v_ft_s, z[0], h_ft, z[0], 0.0, eta, 0.0])
    u = np.array([z[1], 0.0, delta_ao_rad, z[2], z[3]])
    return TrimPoint(eta, x, u, res, its, _within_limits(u, params))
