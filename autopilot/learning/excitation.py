"""Exploration signals ``e(t)`` added to the learning input ``v = -K0 z + e`` (Algorithm 1, 2).

A sum of sinusoids per input channel, drawn independently per channel (the same signal on both
inputs makes the data rank deficient: 35 of 42 columns on the VFA), with random phases,
log-uniform frequencies in a band and a target rms. The seed paper's eq. (38),
``e = 1000 sum_{i=1}^{200} sin(w_i t)`` with ``w_i`` uniform in [-200, 200] rad/s, is available
as :func:`paper_eq38` (its amplitude keeps any real actuator saturated;
``docs/theory/irl.md`` section 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SumOfSines:
    """``e_c(t) = sum_k a[c, k] sin(w[c, k] t + phi[c, k])`` for channels ``c``.

    Attributes are arrays of shape ``(n_channels, n_sines)``: ``amplitudes`` (signal units),
    ``frequencies_rad_s`` and ``phases_rad``.
    """

    amplitudes: np.ndarray
    frequencies_rad_s: np.ndarray
    phases_rad: np.ndarray

    @property
    def n_channels(self) -> int:
        return self.amplitudes.shape[0]

    @property
    def max_frequency_rad_s(self) -> float:
        return float(np.max(np.abs(self.frequencies_rad_s)))

    @property
    def rms(self) -> np.ndarray:
        """Long-run rms per channel, ``sqrt(sum a^2 / 2)`` (distinct frequencies)."""
        return np.sqrt(0.5 * np.sum(self.amplitudes**2, axis=1))

    def __call__(self, t):
        """``e(t)``: shape ``(n_channels,)`` for scalar ``t``, ``(len(t), n_channels)`` else."""
        t_arr = np.asarray(t, float)
        arg = self.frequencies_rad_s * t_arr[..., None, None] + self.phases_rad
        return np.sum(self.amplitudes * np.sin(arg), axis=-1)


def sum_of_sines(
    n_channels: int,
    *,
    n_sines: int = 50,
    band_rad_s: tuple[float, float] = (0.2, 50.0),
    rms: float | np.ndarray = 1e-5,
    seed: int = 0,
    identical_channels: bool = False,
) -> SumOfSines:
    """Seeded multisine: independent frequencies and phases per channel, equal amplitudes.

    ``rms`` is the target rms per channel (scalar or one per channel). Frequencies are drawn
    log-uniformly in ``band_rad_s``. ``identical_channels=True`` repeats channel 0 on every
    channel (only to show the rank deficiency it causes).
    """
    if n_channels < 1 or n_sines < 1:
        raise ValueError("need at least one channel and one sinusoid")
    lo, hi = band_rad_s
    if not 0 < lo < hi:
        raise ValueError(f"band must satisfy 0 < low < high, got {band_rad_s}")
    rng = np.random.default_rng(seed)
    w = np.exp(rng.uniform(np.log(lo), np.log(hi), size=(n_channels, n_sines)))
    phi = rng.uniform(0.0, 2 * np.pi, size=(n_channels, n_sines))
    if identical_channels:
        w[:] = w[0]
        phi[:] = phi[0]
    rms_c = np.broadcast_to(np.asarray(rms, float), (n_channels,))
    a = np.repeat((rms_c * np.sqrt(2.0 / n_sines))[:, None], n_sines, axis=1)
    return SumOfSines(amplitudes=a, frequencies_rad_s=w, phases_rad=phi)


def paper_eq38(
    n_channels: int,
    *,
    seed: int = 0,
    amplitude: float = 1000.0,
    n_sines: int = 200,
    max_frequency_rad_s: float = 200.0,
    identical_channels: bool = False,
) -> SumOfSines:
    """The seed paper's eq. (38): ``e = 1000 sum_{i=1}^{200} sin(w_i t)``, ``w_i ~ U[-200, 200]``.

    The paper writes one scalar ``e``; drawing it independently per channel (the default here)
    is what makes the rank condition attainable. Zero phases, as printed.
    """
    rng = np.random.default_rng(seed)
    w = rng.uniform(-max_frequency_rad_s, max_frequency_rad_s, size=(n_channels, n_sines))
    if identical_channels:
        w[:] = w[0]
    return SumOfSines(
        amplitudes=np.full((n_channels, n_sines), float(amplitude)),
        frequencies_rad_s=w,
        phases_rad=np.zeros((n_channels, n_sines)),
    )
