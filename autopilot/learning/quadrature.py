"""Composite Newton-Cotes weights for the interval integrals ``I_zz``, ``I_zv`` (eq. (26) data).

Each learning interval ``[t_j, t_j + dT]`` holds ``k + 1`` equally spaced samples, step
``h = dT / k``. The quadrature error times the conditioning of the data sets the accuracy of
Algorithm 1 (``docs/theory/irl.md`` section 2): the trapezoid rule (error O(h^2)) is unusable,
Simpson (O(h^4)) needs many sub-steps, composite Boole (O(h^6)) with 20-40 samples per interval
reaches 1e-8. Boole is the default.
"""

from __future__ import annotations

import numpy as np

RULES = ("boole", "simpson", "trapezoid")
_PANEL = {  # (steps per panel, panel weights without the common factor, common factor / h)
    "trapezoid": (1, np.array([1.0, 1.0]), 0.5),
    "simpson": (2, np.array([1.0, 4.0, 1.0]), 1.0 / 3.0),
    "boole": (4, np.array([7.0, 32.0, 12.0, 32.0, 7.0]), 2.0 / 45.0),
}


def steps_multiple(rule: str) -> int:
    """The number of steps per interval must be a multiple of this for ``rule``."""
    return _PANEL[_check(rule)][0]


def interval_weights(rule: str, k: int, h: float) -> np.ndarray:
    """Weights ``w`` (length ``k + 1``) with ``int f ~ sum_s w[s] f(t_j + s h)``."""
    steps, panel, factor = _PANEL[_check(rule)]
    if k < steps or k % steps:
        raise ValueError(f"{rule} needs a positive multiple of {steps} steps per interval, got {k}")
    w = np.zeros(k + 1)
    for start in range(0, k, steps):
        w[start:start + steps + 1] += panel
    return w * factor * h


def _check(rule: str) -> str:
    if rule not in _PANEL:
        raise ValueError(f"unknown quadrature rule {rule!r}; choose one of {RULES}")
    return rule


def running_weights(n: int) -> np.ndarray:
    """Weights ``W`` (n x (n + 1)) with ``int_{t_0}^{t_j} f ~ sum_i W[j - 1, i] f(t_i)`` for
    ``n + 1`` samples one unit apart (multiply by the step ``h``).

    Each unit interval integrates the cubic through the four nearest samples (fewer when
    ``n < 3``): fourth order, for integrating a measured rate across the sub-samples of one
    control step (the airspeed of Algorithm 2's data from ``V'``).
    """
    if n < 1:
        raise ValueError(f"need at least one interval, got {n}")
    W = np.zeros((n, n + 1))
    span = min(3, n)
    for j in range(n):  # interval [j, j + 1]
        lo = min(max(j - 1, 0), n - span)
        nodes = np.arange(lo, lo + span + 1, dtype=float)
        for i, node in enumerate(nodes):
            others = np.delete(nodes, i)
            basis = np.poly1d(np.poly(others)) / np.prod(node - others)
            antiderivative = basis.integ()
            W[j, lo + i] += antiderivative(j + 1.0) - antiderivative(float(j))
        if j:
            W[j] += W[j - 1]
    return W
