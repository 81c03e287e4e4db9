"""US 1976 standard atmosphere in imperial units (ft, slug, degR, lbf).

Layers by geopotential altitude with their lapse rates; the base pressure and
density of each layer follow from the sea-level values by the hydrostatic
equation, so only sea level and the lapse-rate table are data:

- gradient layer: T = T_b + K (H - H_b),
  p = p_b (T/T_b)^(-g0/(K R)),  rho = rho_b (T/T_b)^(-g0/(K R) - 1)
- isothermal layer: p = p_b exp(-g0 (H - H_b)/(R T_b)), rho likewise.

Geometric altitude h converts to geopotential H = R_E h / (R_E + h). The
constants are those of the reference model (sim-vfa's atmosphere4.m, after
Ward and Strganac): at 40,000 ft this gives rho = 5.8727e-4 slug/ft^3, the
value behind the published trims.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

GAS_CONSTANT_FT2_S2_R = 1716.55
G0_FT_S2 = 32.17405
EARTH_RADIUS_FT = 20_926_476.0
SEA_LEVEL_TEMPERATURE_R = 518.67
SEA_LEVEL_PRESSURE_LBF_FT2 = 2116.22
SEA_LEVEL_DENSITY_SLUG_FT3 = 0.00237691267925741

# (base geopotential altitude ft, lapse rate degR/ft) of each layer, from sea level up.
_LAYERS: tuple[tuple[float, float], ...] = (
    (0.0, -0.00356616),
    (36_089.239, 0.0),
    (65_616.798, 0.00054864),
    (104_986.878, 0.00153619),
    (154_199.475, 0.0),
    (170_603.675, -0.00109728),
    (200_131.234, -0.00219456),
    (259_186.352, 0.0),
)
MAX_GEOPOTENTIAL_FT = 295_000.0


def _layer_state(h_b: float, k: float, t_b: float, p_b: float, r_b: float, h: float):
    """Temperature, pressure, density at geopotential ``h`` inside one layer."""
    if k == 0.0:
        ratio = math.exp(-G0_FT_S2 * (h - h_b) / (t_b * GAS_CONSTANT_FT2_S2_R))
        return t_b, p_b * ratio, r_b * ratio
    t_ratio = 1.0 + k * (h - h_b) / t_b
    expo = -G0_FT_S2 / (k * GAS_CONSTANT_FT2_S2_R)
    return t_b * t_ratio, p_b * t_ratio**expo, r_b * t_ratio ** (expo - 1.0)


@lru_cache(maxsize=1)
def layer_bases() -> tuple[tuple[float, float, float, float, float], ...]:
    """(H_b, K, T_b, p_b, rho_b) of every layer, derived from sea level."""
    bases = []
    t_b, p_b, r_b = SEA_LEVEL_TEMPERATURE_R, SEA_LEVEL_PRESSURE_LBF_FT2, SEA_LEVEL_DENSITY_SLUG_FT3
    for i, (h_b, k) in enumerate(_LAYERS):
        bases.append((h_b, k, t_b, p_b, r_b))
        if i + 1 < len(_LAYERS):
            t_b, p_b, r_b = _layer_state(h_b, k, t_b, p_b, r_b, _LAYERS[i + 1][0])
    return tuple(bases)


def geopotential_ft(h_geometric_ft: float) -> float:
    """H = R_E h / (R_E + h)."""
    return EARTH_RADIUS_FT * h_geometric_ft / (EARTH_RADIUS_FT + h_geometric_ft)


def atmosphere(h_geometric_ft: float) -> tuple[float, float, float]:
    """Temperature (degR), pressure (lbf/ft^2) and density (slug/ft^3) at geometric altitude.

    Raises ``ValueError`` outside 0..295,000 ft geopotential or for non-finite input.
    """
    if not math.isfinite(h_geometric_ft):
        raise ValueError(f"altitude must be finite, got {h_geometric_ft}")
    h = geopotential_ft(h_geometric_ft)
    if not 0.0 <= h <= MAX_GEOPOTENTIAL_FT:
        raise ValueError(
            f"altitude {h_geometric_ft:.1f} ft is outside the standard atmosphere "
            f"(0..{MAX_GEOPOTENTIAL_FT:.0f} ft geopotential)"
        )
    bases = layer_bases()
    for i in range(len(bases) - 1, -1, -1):
        if h >= bases[i][0]:
            return _layer_state(*bases[i], h)
    raise AssertionError("unreachable: h >= 0 always finds a layer")


def density_slug_ft3(h_geometric_ft: float) -> float:
    """Air density at geometric altitude (slug/ft^3)."""
    return atmosphere(h_geometric_ft)[2]


def _base_table() -> np.ndarray:
    """The layer bases as an (8, 5) array for the compiled density function."""
    return np.array(layer_bases(), dtype=np.float64)


_BASES = _base_table()


@njit(cache=True)
def density_fast(h_geometric_ft: float) -> float:
    """Compiled density (slug/ft^3) for the integrator's inner loop; NaN outside the table.

    Same formulas as ``atmosphere``; it returns NaN instead of raising so the
    control loop never throws (the plant reports the non-finite state).
    """
    h = EARTH_RADIUS_FT * h_geometric_ft / (EARTH_RADIUS_FT + h_geometric_ft)
    if not (h >= 0.0 and h <= MAX_GEOPOTENTIAL_FT):
        return math.nan
    i = _BASES.shape[0] - 1
    while h < _BASES[i, 0]:
        i -= 1
    h_b, k, t_b, r_b = _BASES[i, 0], _BASES[i, 1], _BASES[i, 2], _BASES[i, 4]
    if k == 0.0:
        return r_b * math.exp(-G0_FT_S2 * (h - h_b) / (t_b * GAS_CONSTANT_FT2_S2_R))
    t_ratio = 1.0 + k * (h - h_b) / t_b
    return r_b * t_ratio ** (-G0_FT_S2 / (k * GAS_CONSTANT_FT2_S2_R) - 1.0)
