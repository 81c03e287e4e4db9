"""Online accumulation of the IRL data matrices ``delta_zz``, ``I_zz``, ``I_zv`` (eq. (26)).

Over ``N`` intervals ``[t_{j-1}, t_j]`` of length ``dT`` (seed paper, text before eq. (26), with
the corrections of ``docs/theory/irl.md`` section 1):

- ``delta_zz[j] = zhat(t_j) - zhat(t_{j-1})`` with ``zhat = [z_a z_b]_{a <= b}`` (q columns,
  ``q = n_z (n_z + 1) / 2``);
- ``I_zz[j] = int z (x) z`` over the interval; only the q distinct products are kept
  (:attr:`IrlData.I_zz` rebuilds the paper's ``n_z^2`` columns);
- ``I_zv[j] = int v (x) z`` (``m n_z`` columns; the paper's "I_zy, l x m(n+p)/2" is wrong),
  column ``a n_z + b`` holding ``int v_a z_b`` so that ``I_zv[j] @ W.ravel() = int v^T W z``.

:class:`IntervalAccumulator` takes one sample ``(t, z, v)`` per control step, as a running
autopilot produces them, and keeps only the current interval's ``k + 1`` samples (O(interval)
memory), plus one row per finished interval. :func:`accumulate` does the same for recorded
arrays in one vectorized pass (tests, offline analysis); both give identical rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .quadrature import interval_weights


@dataclass(frozen=True)
class IrlData:
    """The data of eq. (26) for ``N`` intervals (rows).

    ``delta_zz`` (N, q), ``I_zz_distinct`` (N, q) with columns ``int z_a z_b`` for ``a <= b``,
    ``I_zv`` (N, m n_z). ``n_dropped`` counts intervals discarded for non-finite samples or
    timing gaps.
    """

    delta_zz: np.ndarray
    I_zz_distinct: np.ndarray
    I_zv: np.ndarray
    n_z: int
    m: int
    interval_s: float
    n_dropped: int = 0

    @property
    def n_intervals(self) -> int:
        return self.delta_zz.shape[0]

    @property
    def I_zz(self) -> np.ndarray:
        """The paper's ``N x n_z^2`` form, rows ``int z (x) z``."""
        full = np.zeros((self.n_intervals, self.n_z, self.n_z))
        iu = np.triu_indices(self.n_z)
        full[:, iu[0], iu[1]] = self.I_zz_distinct
        full[:, iu[1], iu[0]] = self.I_zz_distinct
        return full.reshape(self.n_intervals, -1)

    def centered(self) -> IrlData:
        """The rows minus their column means: eq. (26) holds row by row and has no
        constant term, so it holds for differences of rows too, while a constant offset
        of the regressors drops out. Noisy sensors give exactly that: each interval's
        ``int z (x) z`` carries the (stationary) noise covariance times dT, and
        ``int z (x) v`` its share through the feedback v = -K z. Costs one row."""
        def c(a):
            return a - a.mean(axis=0, keepdims=True)

        return IrlData(c(self.delta_zz), c(self.I_zz_distinct), c(self.I_zv), self.n_z,
                       self.m, self.interval_s, self.n_dropped)

    def rows(self, start: int = 0, stop: int | None = None, step: int = 1) -> IrlData:
        """A copy holding rows ``start:stop:step`` only."""
        s = slice(start, stop, step)
        return IrlData(self.delta_zz[s], self.I_zz_distinct[s], self.I_zv[s],
                       self.n_z, self.m, self.interval_s, self.n_dropped)


def _interval_rows(Zs: np.ndarray, Vs: np.ndarray, w: np.ndarray, iu):
    """Rows for intervals given samples ``Zs`` (..., k+1, n_z), ``Vs`` (..., k+1, m)."""
    zz0 = Zs[..., 0, iu[0]] * Zs[..., 0, iu[1]]
    zz1 = Zs[..., -1, iu[0]] * Zs[..., -1, iu[1]]
    izz = np.einsum("s,...sa,...sb->...ab", w, Zs, Zs)[..., iu[0], iu[1]]
    izv = np.einsum("s,...sa,...sb->...ab", w, Vs, Zs)
    return zz1 - zz0, izz, izv.reshape(*izv.shape[:-2], -1)


class IntervalAccumulator:
    """Per-sample accumulation of :class:`IrlData` with a fixed sample step.

    Parameters
    ----------
    n_z, m : dimensions of ``z`` and ``v``.
    samples_per_interval : ``k``, sample steps per interval (a multiple of 4 for Boole).
    sample_step_s : ``h``; samples must arrive every ``h`` seconds (``dT = k h``).
    rule : ``"boole"`` (default), ``"simpson"`` or ``"trapezoid"``.
    start_time_s : samples before this time are ignored (e.g. Algorithm 2's parameterization
        transient).
    max_intervals : stop collecting after this many rows (``N``); ``None`` for no limit.
    time_tolerance : allowed relative jitter of the sample step before an interval is dropped.

    Feed with :meth:`add`; read with :meth:`data`. A non-finite sample or a timing gap drops the
    interval in progress (counted in ``n_dropped``) and collection resumes at the next good
    sample: a corrupt sample never enters the data.
    """

    def __init__(self, n_z: int, m: int, samples_per_interval: int, sample_step_s: float,
                 rule: str = "boole", start_time_s: float = -np.inf,
                 max_intervals: int | None = None, time_tolerance: float = 1e-3):
        self.n_z, self.m, self.k = int(n_z), int(m), int(samples_per_interval)
        self.h = float(sample_step_s)
        if not (self.h > 0 and np.isfinite(self.h)):
            raise ValueError(f"sample step must be positive and finite, got {sample_step_s}")
        self.rule = rule
        self._w = interval_weights(rule, self.k, self.h)
        self._iu = np.triu_indices(self.n_z)
        self.start_time_s = float(start_time_s)
        self.max_intervals = max_intervals
        self._tol = time_tolerance * self.h
        self._Z = np.empty((self.k + 1, self.n_z))
        self._V = np.empty((self.k + 1, self.m))
        self._rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.n_dropped = 0
        self.n_rejected_samples = 0
        self._fill = 0
        self._t_last = np.nan

    @property
    def n_intervals(self) -> int:
        return len(self._rows)

    @property
    def full(self) -> bool:
        return self.max_intervals is not None and len(self._rows) >= self.max_intervals

    def add(self, t: float, z, v) -> bool:
        """Take one sample; returns True when it completed an interval (a new data row).

        ``v`` should be the measured actuator rate when available (a rate-limited actuator does
        not follow the commanded ``v``).
        """
        if self.full or t < self.start_time_s:
            return False
        z = np.asarray(z, float)
        v = np.asarray(v, float)
        if not (np.isfinite(t) and np.all(np.isfinite(z)) and np.all(np.isfinite(v))):
            self.n_rejected_samples += 1
            self._drop()
            return False
        if self._fill and abs(t - self._t_last - self.h) > self._tol:
            self._drop()  # a gap or a jittered step: the quadrature would be wrong
        self._Z[self._fill] = z
        self._V[self._fill] = v
        self._fill += 1
        self._t_last = t
        if self._fill < self.k + 1:
            return False
        self._rows.append(_interval_rows(self._Z, self._V, self._w, self._iu))
        self._Z[0], self._V[0] = self._Z[-1], self._V[-1]
        self._fill = 1
        return True

    def _drop(self) -> None:
        if self._fill > 1:
            self.n_dropped += 1
        self._fill = 0

    def data(self) -> IrlData:
        """The rows collected so far as :class:`IrlData`."""
        q, mz = self.n_z * (self.n_z + 1) // 2, self.m * self.n_z
        if not self._rows:
            empty = np.zeros((0, q))
            return IrlData(empty, empty.copy(), np.zeros((0, mz)), self.n_z, self.m,
                           self.k * self.h, self.n_dropped)
        dzz, izz, izv = (np.array(c) for c in zip(*self._rows, strict=True))
        return IrlData(dzz, izz, izv, self.n_z, self.m, self.k * self.h, self.n_dropped)


def accumulate(Z, V, samples_per_interval: int, sample_step_s: float,
               rule: str = "boole") -> IrlData:
    """Vectorized :class:`IrlData` from uniformly sampled arrays ``Z`` (T, n_z), ``V`` (T, m).

    Uses ``N = (T - 1) // k`` whole intervals starting at sample 0; one einsum over an
    ``(N, k + 1, .)`` view (about 300x faster than a per-sample Kronecker loop).
    """
    Z = np.asarray(Z, float)
    V = np.asarray(V, float)
    k = int(samples_per_interval)
    N = (Z.shape[0] - 1) // k
    idx = np.arange(N)[:, None] * k + np.arange(k + 1)[None, :]
    w = interval_weights(rule, k, sample_step_s)
    iu = np.triu_indices(Z.shape[1])
    dzz, izz, izv = _interval_rows(Z[idx], V[idx], w, iu)
    return IrlData(dzz, izz, izv, Z.shape[1], V.shape[1], k * sample_step_s)
