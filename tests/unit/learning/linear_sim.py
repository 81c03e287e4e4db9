"""Exact simulation of linear closed loops driven by a sum of sinusoids (test helper).

``w' = F w + G e(t)`` with ``e`` a :class:`SumOfSines`. Over a step ``h`` the forced response
of one sinusoid ``a sin(omega t + phi)`` on input column ``c`` is exactly
``Im(a exp(i(omega t_k + phi)) (i omega I - F)^-1 (exp(i omega h) I - expm(F h)) G[:, c])``,
so the samples are exact to round-off (no integration error enters the learning tests).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from autopilot.learning.excitation import SumOfSines


def simulate(F, G, w0, excitation: SumOfSines, step_s: float, n_steps: int):
    """States ``W`` (n_steps + 1, n_w) at ``t_k = k step_s`` and the times."""
    F = np.asarray(F, float)
    n_w = F.shape[0]
    Phi = sla.expm(F * step_s)
    chan = np.repeat(np.arange(excitation.n_channels), excitation.amplitudes.shape[1])
    om = excitation.frequencies_rad_s.ravel()
    amp = excitation.amplitudes.ravel()
    ph = excitation.phases_rad.ravel()
    eye = np.eye(n_w)
    g = np.empty((om.size, n_w), complex)
    for s in range(om.size):
        g[s] = np.linalg.solve(1j * om[s] * eye - F,
                               (np.exp(1j * om[s] * step_s) * eye - Phi) @ G[:, chan[s]])
    t = np.arange(n_steps + 1) * step_s
    W = np.empty((n_steps + 1, n_w))
    W[0] = w0
    chunk = 2000
    for k0 in range(0, n_steps, chunk):
        k1 = min(k0 + chunk, n_steps)
        phase = amp * np.exp(1j * (np.outer(t[k0:k1], om) + ph))
        forcing = (phase @ g).imag
        for k in range(k0, k1):
            W[k + 1] = Phi @ W[k] + forcing[k - k0]
    return t, W
