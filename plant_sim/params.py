"""Parameters of the three-wing very flexible aircraft (VFA), defined once.

Imperial units throughout (ft, slug, lbf, s, rad), as in Gibson, Annaswamy and
Lavretsky (AIAA 2011-6202) and the public MATLAB model the seed paper used
(sim-vfa). Values and their meanings come from ``data/vfa-reference.json``,
the project's copy of the published reference numbers.

Two model variants:

``Variant.SIM_VFA`` (default)
    Reproduces the published trims, poles and matrices. Keeps two quirks of the
    reference code: the outer-panel height ``l1 = s/2 - (s/3) sin(eta)`` and
    ``cos(eta**2)`` in the hinge inertia ``d3``.
``Variant.GEOMETRIC``
    The geometry as derived: ``l1 = (s/6) sin(eta)`` and ``cos(eta)**2``.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, replace


class Variant(enum.Enum):
    """Model variant (see module docstring)."""

    SIM_VFA = "sim-vfa"
    GEOMETRIC = "geometric"

    @classmethod
    def parse(cls, name: str) -> Variant:
        """Return the variant called ``name``; ``ValueError`` lists the known names."""
        for v in cls:
            if v.value == name:
                return v
        known = ", ".join(v.value for v in cls)
        raise ValueError(f"unknown model variant {name!r} (known: {known})")


STATE_NAMES: tuple[str, ...] = (
    "V_ft_s", "alpha_rad", "h_ft", "theta_rad", "q_rad_s", "eta_rad", "eta_dot_rad_s",
)
"""Order of the 7-state vector X (seed paper eq. (1))."""

INPUT_NAMES: tuple[str, ...] = (
    "thrust_lbf", "delta_ac_rad", "delta_ao_rad", "delta_ec_rad", "delta_eo_rad",
)
"""Order of the 5-input vector U: total thrust, centre/outer aileron, centre/outer elevator."""

N_STATES = len(STATE_NAMES)
N_INPUTS = len(INPUT_NAMES)


@dataclass(frozen=True)
class ActuatorLimits:
    """Position and rate limits of the five actuators, in ``INPUT_NAMES`` order.

    Position limits are those sim-vfa uses for trimming: thrust 0..2000 lbf,
    ailerons +-0.2 rad, elevators +-1 rad. Rate limits are per second; ``inf``
    disables a rate limit.
    """

    lower: tuple[float, ...] = (0.0, -0.2, -0.2, -1.0, -1.0)
    upper: tuple[float, ...] = (2000.0, 0.2, 0.2, 1.0, 1.0)
    rate: tuple[float, ...] = (1000.0, 2.0, 2.0, 2.0, 2.0)

    def __post_init__(self) -> None:
        for name in ("lower", "upper", "rate"):
            vals = getattr(self, name)
            if len(vals) != N_INPUTS:
                raise ValueError(f"actuator {name} needs {N_INPUTS} values, got {len(vals)}")
            if any(math.isnan(v) for v in vals):
                raise ValueError(f"actuator {name} limits must not be NaN")
        for lo, hi, r, n in zip(self.lower, self.upper, self.rate, INPUT_NAMES, strict=True):
            if not lo < hi:
                raise ValueError(f"actuator {n}: lower limit {lo} must be below upper {hi}")
            if not r > 0:
                raise ValueError(f"actuator {n}: rate limit must be positive, got {r}")


@dataclass(frozen=True)
class VfaParameters:
    """Physical parameters of the VFA (Gibson 2011 Table 1 as coded in sim-vfa).

    Attributes are named with their units. ``rho_slug_ft3 = None`` means the US
    1976 standard atmosphere at the current altitude.
    """

    g_ft_s2: float = 32.2
    panel_weight_lbf: float = 300.0
    """Weight of ONE panel; m* = W/g = 9.3168 slug (Gibson's printed 100 slug cannot fly)."""
    ixx_over_m_ft2: float = 30.0
    iyy_over_m_ft2: float = 2.0
    izz_over_m_ft2: float = 18.0
    span_ft: float = 80.0
    """Span s of ONE panel (total span 240 ft)."""
    chord_ft: float = 8.0
    tail_span_ft: float = 20.0
    tail_chord_ft: float = 2.0
    boom_ft: float = 36.0
    cl_alpha_per_rad: float = 2.0 * math.pi
    cl_delta_per_rad: float = 2.0
    cm_0: float = 0.025
    cm_delta_per_rad: float = -0.25
    cm_alpha_per_rad: float = 0.0
    cd_0: float = 0.007
    kappa_d: float = 0.07
    kappa_k_ftlbf_rad: float = 4900.0
    kappa_c_ftlbfs_rad: float = 141400.0
    rho_slug_ft3: float | None = None
    drag_freestream_qbar: bool = True
    """Wing drag with the free-stream qbar (sim-vfa) instead of the panel's local qbar_i."""
    tail_drag: bool = False
    """sim-vfa omits tail drag; Gibson eq. (41) includes it."""
    variant: Variant = Variant.SIM_VFA
    actuators: ActuatorLimits = field(default_factory=ActuatorLimits)

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if isinstance(value, float) and not math.isfinite(value):
                raise ValueError(f"parameter {name} must be finite, got {value}")
        positive = ("g_ft_s2", "panel_weight_lbf", "ixx_over_m_ft2", "iyy_over_m_ft2",
                    "izz_over_m_ft2", "span_ft", "chord_ft", "tail_span_ft", "tail_chord_ft")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"parameter {name} must be positive, got {getattr(self, name)}")
        if self.rho_slug_ft3 is not None and not (
            math.isfinite(self.rho_slug_ft3) and self.rho_slug_ft3 > 0
        ):
            raise ValueError(f"rho_slug_ft3 must be positive or None, got {self.rho_slug_ft3}")

    @property
    def panel_mass_slug(self) -> float:
        """m* = W / g."""
        return self.panel_weight_lbf / self.g_ft_s2

    @property
    def mass_slug(self) -> float:
        """m = 3 m*."""
        return 3.0 * self.panel_mass_slug

    def with_variant(self, variant: Variant | str) -> VfaParameters:
        """A copy with another model variant."""
        if isinstance(variant, str):
            variant = Variant.parse(variant)
        return replace(self, variant=variant)


DEFAULT_PARAMS = VfaParameters()
