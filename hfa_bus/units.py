"""Unit conversions between the imperial plant/learning code and the SI bus and MAVLink.

Defined once here; each component converts at one named boundary
(``plant_sim.boundary`` for the plant, ``autopilot.boundary`` for the autopilot).
"""

from __future__ import annotations

FT_TO_M = 0.3048
"""Exact by definition (international foot)."""
M_TO_FT = 1.0 / FT_TO_M
LBF_TO_N = 4.4482216152605
"""Pound-force in newtons (exact by definition)."""
N_TO_LBF = 1.0 / LBF_TO_N
