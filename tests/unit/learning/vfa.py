"""The VFA design model at eta = 5 deg for the learning tests (test helper)."""

from __future__ import annotations

import functools

import numpy as np

from autopilot.learning.augmented import AugmentedSystem, augment

ETA_RAD = np.deg2rad(5.0)


@functools.lru_cache(maxsize=1)
def design_matrices() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A_p, B_p, C_p)`` from ``plant_sim.linearize.design_model`` at eta = 5 deg."""
    from plant_sim.linearize import design_model

    dm = design_model(ETA_RAD)
    return np.array(dm.A), np.array(dm.B), np.array(dm.C)


def system() -> AugmentedSystem:
    return augment(*design_matrices())
