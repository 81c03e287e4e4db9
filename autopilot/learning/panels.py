"""IRL data from control steps with sub-samples: exact for a sampled-data autopilot.

A digital autopilot holds its control rate v constant over each control step
(the plant ramps the actuators from one command to the next), so on step
[t_k, t_k+1] the signal z obeys z' = A z + B v_k with v_k constant: z is
smooth inside the step and has a kink (z' jumps by B (v_k - v_k-1)) at every
step boundary. A quadrature across the boundaries (samples at the control
rate only) therefore loses its order: at 100 Hz on the VFA the identity of
eq. (24) then holds only to about 3e-3 relative, which the data's condition
number turns into a useless gain.

Here every control step is one quadrature panel over its sub-samples (the
plant's physics steps, carried by ``SensorBurst``), with the kinks on the
panel ends:

    int_step z (x) z dt  = sum_s w_s z_s (x) z_s          (Boole for 4 sub-steps)
    int_step z (x) v dt  = (sum_s w_s z_s) (x) v_k         (exact: v constant)

and an IRL interval of eq. (26) is a whole number of control steps. The rows
have the layout of ``accumulator.IrlData`` (upper-triangle ``I_zz``, ``I_zv``
as kron(v, z)), so the solvers take them unchanged.
"""

from __future__ import annotations

import numpy as np

from autopilot.learning.accumulator import IrlData
from autopilot.learning.quadrature import interval_weights, steps_multiple


def panel_rule(n_sub: int) -> str:
    """The highest-order composite rule that fits ``n_sub`` sub-steps."""
    for rule in ("boole", "simpson"):
        if n_sub >= steps_multiple(rule) and n_sub % steps_multiple(rule) == 0:
            return rule
    return "trapezoid"


class PanelAccumulator:
    """Accumulates :class:`IrlData` one control step (panel) at a time.

    Parameters
    ----------
    n_z, m : dimensions of z and v.
    steps_per_interval : control steps per IRL interval (dT = this times the control period).
    max_intervals : stop after this many rows (N).

    Feed with :meth:`add_step`; a non-finite sample, a missing step or a change
    of sub-step drops the interval in progress (counted in ``n_dropped``).
    """

    def __init__(self, n_z: int, m: int, steps_per_interval: int,
                 max_intervals: int | None = None) -> None:
        if steps_per_interval < 1:
            raise ValueError("an interval needs at least one control step")
        self.n_z, self.m, self.k = int(n_z), int(m), int(steps_per_interval)
        self.max_intervals = max_intervals
        self._iu = np.triu_indices(self.n_z)
        self._rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._weights: dict[tuple[int, float], np.ndarray] = {}
        self.n_dropped = 0
        self.interval_s = float("nan")
        self._reset_interval()

    def _reset_interval(self) -> None:
        self._steps = 0
        self._z_start: np.ndarray | None = None
        self._izz = np.zeros(len(self._iu[0]))
        self._izv = np.zeros(self.m * self.n_z)
        self._last_step: int | None = None
        self._h: float | None = None
        self._t_interval = 0.0

    @property
    def n_intervals(self) -> int:
        return len(self._rows)

    @property
    def full(self) -> bool:
        return self.max_intervals is not None and len(self._rows) >= self.max_intervals

    def _w(self, n_sub: int, h_sub: float) -> np.ndarray:
        key = (n_sub, round(h_sub, 12))
        if key not in self._weights:
            self._weights[key] = interval_weights(panel_rule(n_sub), n_sub, h_sub)
        return self._weights[key]

    def drop(self) -> None:
        """Abandon the interval in progress (e.g. a lost sensor step)."""
        if self._steps:
            self.n_dropped += 1
        self._reset_interval()

    def add_step(self, step: int, Z, v, h_sub: float) -> bool:
        """One control step: samples ``Z`` (n_sub + 1, n_z) from its start to its end
        (sub-step ``h_sub``) and the constant rate ``v`` (m,) applied over it, or ``v`` at
        the same sub-samples (n_sub + 1, m) when it is not constant over the step.

        Returns True when this step completed an interval (a new data row).
        """
        if self.full:
            return False
        Z = np.asarray(Z, float)
        v = np.asarray(v, float)
        v_ok = v.shape == (self.m,) or (v.ndim == 2 and v.shape == (Z.shape[0], self.m))
        ok = (Z.ndim == 2 and Z.shape[1] == self.n_z and Z.shape[0] >= 2 and v_ok
              and np.all(np.isfinite(Z)) and np.all(np.isfinite(v)) and h_sub > 0)
        contiguous = self._last_step is None or step == self._last_step + 1
        same_h = self._h is None or abs(h_sub - self._h) <= 1e-9 * h_sub
        if not (ok and contiguous and same_h):
            self.drop()
            if not ok:
                return False
        if self._steps == 0:
            self._z_start = Z[0].copy()
            self._h = h_sub
        w = self._w(Z.shape[0] - 1, h_sub)
        self._izz += np.einsum("s,sa,sb->ab", w, Z, Z)[self._iu]
        if v.ndim == 1:
            self._izv += np.outer(v, w @ Z).ravel()
        else:  # v at every sub-sample (filtered signals: smooth, not constant)
            self._izv += np.einsum("s,sa,sb->ab", w, v, Z).ravel()
        self._steps += 1
        self._last_step = step
        self._t_interval += h_sub * (Z.shape[0] - 1)
        if self._steps < self.k:
            return False
        zs, ze = self._z_start, Z[-1]
        dzz = ze[self._iu[0]] * ze[self._iu[1]] - zs[self._iu[0]] * zs[self._iu[1]]
        self._rows.append((dzz, self._izz.copy(), self._izv.copy()))
        self.interval_s = self._t_interval
        last = step
        self._reset_interval()
        self._last_step = last  # the next interval starts where this one ended
        return True

    def data(self) -> IrlData:
        """The rows collected so far."""
        q, mz = len(self._iu[0]), self.m * self.n_z
        if not self._rows:
            return IrlData(np.zeros((0, q)), np.zeros((0, q)), np.zeros((0, mz)), self.n_z,
                           self.m, self.interval_s, self.n_dropped)
        dzz, izz, izv = (np.array(c) for c in zip(*self._rows, strict=True))
        return IrlData(dzz, izz, izv, self.n_z, self.m, self.interval_s, self.n_dropped)
