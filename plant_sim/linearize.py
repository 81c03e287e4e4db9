"""Linearization of the VFA about a trim, and the seed paper's design model.

Full model: A = df/dX (7 x 7), B = df/dU (7 x 5) at (X0, U0).

Design model (seed paper Sec. III): drop the altitude, x_p = [V, alpha, theta,
q, eta, eta_dot], u_p = [delta_ao, delta_ec] with the other inputs held at trim,
y = V:

    x_p' = A_p x_p + B_p u_p,   y = C_p x_p,   n = 6, m = 2, p = 1.

Control model (what the autopilot learns on; not the paper's): the same inputs and
output with the altitude KEPT, x_c = [V, alpha, h, theta, q, eta, eta_dot] (n = 7).
Dropping h leaves the learner's z = x_p' unclosed: V' and alpha' depend on h through
the air density (A_full[0, 2] = 6.8e-5 1/s per ft at 5 deg) and h' = V sin(gamma) is
not a function of z, so z' = A_p z + B_p v holds only to about 1e-4 on the plant's own
data, enough to bias repeated learning by cost gaps of 1e-3
(``docs/learning/algorithm1.md``, "Why the learner keeps the altitude").

Jacobians by central differences with steps scaled to each variable
(truncation error ~ h^2 f''' ~ 1e-12 here); ``scheme="richardson"`` combines two
step sizes for a fourth-order estimate and serves as an independent check.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from plant_sim.model import state_derivative
from plant_sim.numdiff import jacobian
from plant_sim.params import DEFAULT_PARAMS, VfaParameters
from plant_sim.trim import TrimPoint, trim_at

DESIGN_STATE_IDX = (0, 1, 3, 4, 5, 6)
"""Indices of x_p = [V, alpha, theta, q, eta, eta_dot] in the 7-state X."""
DESIGN_INPUT_IDX = (2, 3)
"""Indices of u_p = [delta_ao, delta_ec] in the 5-input U."""
DESIGN_STATE_NAMES = ("V_ft_s", "alpha_rad", "theta_rad", "q_rad_s", "eta_rad", "eta_dot_rad_s")
CONTROL_STATE_IDX = (0, 1, 2, 3, 4, 5, 6)
"""Indices of the control model's x_c = [V, alpha, h, theta, q, eta, eta_dot] in X (all)."""
CONTROL_STATE_NAMES = ("V_ft_s", "alpha_rad", "h_ft", "theta_rad", "q_rad_s", "eta_rad",
                       "eta_dot_rad_s")
DESIGN_INPUT_NAMES = ("delta_ao_rad", "delta_ec_rad")


def linearize(f: Callable[[np.ndarray, np.ndarray], np.ndarray], x0, u0,
              scheme: str = "central") -> tuple[np.ndarray, np.ndarray]:
    """A = df/dx, B = df/du of ``f(x, u)`` at (x0, u0)."""
    x0 = np.asarray(x0, dtype=float)
    u0 = np.asarray(u0, dtype=float)
    a = jacobian(lambda x: f(x, u0), x0, scheme=scheme)
    b = jacobian(lambda u: f(x0, u), u0, scheme=scheme)
    return a, b


@dataclass(frozen=True)
class DesignModel:
    """The linearization at a trim: full 7-state matrices and the 6-state design model."""

    trim: TrimPoint
    A_full: np.ndarray
    B_full: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    @property
    def x_trim(self) -> np.ndarray:
        return self.trim.x

    @property
    def u_trim(self) -> np.ndarray:
        return self.trim.u

    @property
    def eta_rad(self) -> float:
        return self.trim.eta_rad

    @property
    def control_model(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A_c, B_c, C_c)`` of the control model (module docstring): 7 x 7, 7 x 2, 1 x 7."""
        ci = list(CONTROL_STATE_IDX)
        c = np.zeros((1, len(ci)))
        c[0, 0] = 1.0
        return (self.A_full[np.ix_(ci, ci)], self.B_full[np.ix_(ci, list(DESIGN_INPUT_IDX))],
                c)

    def poles(self) -> np.ndarray:
        """Eigenvalues of A_p (6-state design model), sorted by real part, descending."""
        return sort_poles(np.linalg.eigvals(self.A))

    def poles_full(self) -> np.ndarray:
        """Eigenvalues of the 7-state A (includes the altitude's zero pole)."""
        return sort_poles(np.linalg.eigvals(self.A_full))

    def as_dict(self) -> dict:
        """JSON-friendly dict (names of vfa-reference.json)."""
        def cplx(p):
            return [[float(v.real), float(v.imag)] for v in p]

        return {
            "eta_deg": math.degrees(self.eta_rad),
            "trim": self.trim.as_dict(),
            "design_model": {
                "states": list(DESIGN_STATE_NAMES), "inputs": list(DESIGN_INPUT_NAMES),
                "output": "V_ft_s",
                "A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(),
                "poles": cplx(self.poles()),
            },
            "control_model": {
                "states": list(CONTROL_STATE_NAMES), "inputs": list(DESIGN_INPUT_NAMES),
                "output": "V_ft_s",
                "A": self.control_model[0].tolist(), "B": self.control_model[1].tolist(),
                "C": self.control_model[2].tolist(),
            },
            "full_model": {"A_7x7": self.A_full.tolist(), "B_7x5": self.B_full.tolist(),
                           "poles_7state_A": cplx(self.poles_full())},
        }


def sort_poles(p: np.ndarray) -> np.ndarray:
    """Sort poles by real part (descending), then imaginary part."""
    return np.array(sorted(p, key=lambda v: (-v.real, -v.imag)))


def design_model(eta_rad: float, params: VfaParameters = DEFAULT_PARAMS,
                 trim: TrimPoint | None = None, scheme: str = "central") -> DesignModel:
    """Trim at ``eta_rad`` (unless ``trim`` is given) and linearize (module docstring)."""
    tp = trim if trim is not None else trim_at(eta_rad, params)
    a, b = linearize(lambda x, u: state_derivative(x, u, params), tp.x, tp.u, scheme=scheme)
    si = list(DESIGN_STATE_IDX)
    a_p = a[np.ix_(si, si)]
    b_p = b[np.ix_(si, list(DESIGN_INPUT_IDX))]
    c_p = np.zeros((1, len(si)))
    c_p[0, 0] = 1.0
    return DesignModel(tp, a, b, a_p, b_p, c_p)
