"""Finite-difference derivatives, shared by trim (Newton) and linearization."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def jacobian(fun: Callable[[np.ndarray], np.ndarray], z0, *, rel_step: float = 1e-6,
             abs_step: float = 1e-7, scheme: str = "central", steps=None) -> np.ndarray:
    """d fun / d z at ``z0`` by finite differences.

    ``central``: (f(z + h) - f(z - h)) / 2h with h = rel_step |z_j| + abs_step, or
    ``steps[j]`` when given (one step per variable, e.g. scaled to its magnitude).
    ``richardson``: (4 D(h/2) - D(h)) / 3 from two central differences, O(h^4).
    """
    z0 = np.asarray(z0, dtype=float)
    f0 = np.asarray(fun(z0), dtype=float)
    jac = np.empty((f0.size, z0.size))

    def central(j: int, h: float) -> np.ndarray:
        dz = np.zeros_like(z0)
        dz[j] = h
        return (np.asarray(fun(z0 + dz)) - np.asarray(fun(z0 - dz))) / (2.0 * h)

    for j in range(z0.size):
        h = steps[j] if steps is not None else rel_step * abs(z0[j]) + abs_step
        if scheme == "central":
            jac[:, j] = central(j, h)
        elif scheme == "richardson":
            big = 100.0 * h  # larger step so that truncation, not round-off, is extrapolated
            jac[:, j] = (4.0 * central(j, big / 2.0) - central(j, big)) / 3.0
        else:
            raise ValueError(f"unknown difference scheme {scheme!r} (central, richardson)")
    return jac
