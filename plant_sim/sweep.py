"""Trim and stability sweep over the dihedral (the seed paper's Figs. 3 and 4).

For each eta: the paper's trim, the design model's poles, and the largest real
part. ``first_unstable_eta`` brackets the first sign change of the largest real
part of eig(A_p) on the sweep grid and refines it by bisection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant_sim.linearize import DesignModel, design_model
from plant_sim.params import DEFAULT_PARAMS, VfaParameters
from plant_sim.trim import ETA_RANGE_RAD, check_eta, trim_at


@dataclass(frozen=True)
class SweepPoint:
    """One eta of the sweep."""

    eta_rad: float
    model: DesignModel

    @property
    def max_real_part(self) -> float:
        return float(np.max(self.model.poles().real))


@dataclass(frozen=True)
class SweepResult:
    points: tuple[SweepPoint, ...]
    first_unstable_eta_rad: float | None
    """None if every eta of the range is stable."""

    def as_dict(self) -> dict:
        return {
            "points": [p.model.as_dict() | {"max_real_part": p.max_real_part}
                       for p in self.points],
            "first_unstable_eta_deg": (None if self.first_unstable_eta_rad is None
                                       else math.degrees(self.first_unstable_eta_rad)),
        }


def max_real_part(eta_rad: float, params: VfaParameters = DEFAULT_PARAMS) -> float:
    """Largest real part of the design model's poles at the trim for ``eta_rad``."""
    return float(np.max(design_model(eta_rad, params).poles().real))


def bisect_unstable(lo_rad: float, hi_rad: float, params: VfaParameters = DEFAULT_PARAMS,
                    tol_rad: float = 1e-7) -> float:
    """Bisection for the eta where the largest real part crosses 0 (stable at lo, not at hi)."""
    if not max_real_part(lo_rad, params) < 0 <= max_real_part(hi_rad, params):
        raise ValueError("bisection needs a stable lower and an unstable upper dihedral")
    while hi_rad - lo_rad > tol_rad:
        mid = 0.5 * (lo_rad + hi_rad)
        if max_real_part(mid, params) < 0:
            lo_rad = mid
        else:
            hi_rad = mid
    return 0.5 * (lo_rad + hi_rad)


def parse_eta_range_deg(spec: str) -> np.ndarray:
    """``"start:stop:step"`` (inclusive, degrees) or a single value -> radians.

    Raises ``ValueError`` with a one-line reason for malformed or out-of-range specs.
    """
    parts = spec.split(":")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"eta range {spec!r} is not start:stop:step in degrees") from None
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f"eta range {spec!r} must be finite")
    if len(vals) == 1:
        grid = np.array(vals)
    elif len(vals) == 3:
        start, stop, step = vals
        if step <= 0 or stop < start:
            raise ValueError(f"eta range {spec!r} needs start <= stop and a positive step")
        count = math.floor((stop - start) / step + 1e-9) + 1
        if count > 10_000:
            raise ValueError(f"eta range {spec!r} has {count} points (at most 10000)")
        grid = start + step * np.arange(count)
    else:
        raise ValueError(f"eta range {spec!r} is not start:stop:step in degrees")
    rad = np.radians(grid)
    for r in rad:
        check_eta(r)
    return rad


def sweep(etas_rad, params: VfaParameters = DEFAULT_PARAMS) -> SweepResult:
    """Trim, linearize and locate the first unstable dihedral over ``etas_rad``."""
    points = []
    for eta in etas_rad:
        dm = design_model(eta, params, trim=trim_at(eta, params))
        points.append(SweepPoint(float(eta), dm))
    first = None
    for a, b in zip(points, points[1:], strict=False):
        if a.max_real_part < 0 <= b.max_real_part:
            first = bisect_unstable(a.eta_rad, b.eta_rad, params)
            break
    if first is None and points and points[0].max_real_part >= 0:
        first = points[0].eta_rad
    return SweepResult(tuple(points), first)


__all__ = ["SweepPoint", "SweepResult", "sweep", "parse_eta_range_deg", "bisect_unstable",
           "ETA_RANGE_RAD"]
