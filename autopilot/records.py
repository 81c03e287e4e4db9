"""What the autopilot keeps of its learning on disk: the learned gain and the last episode.

``learned_gain.json`` (``GAIN_RECORD``) holds the gain in use once one was learned, reloaded at
start (:func:`load_learned_gain`); ``last_episode.json`` (``EPISODE_RECORD``) the last
episode's data, its P_i / K_i history and the verdict, accepted or not, for reports and
post-mortems. Records are built as arrays here and made strict JSON by :func:`jsonable` (in
the solver process when there is one: a few hundred thousand floats).
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from autopilot.boundary import LEARNER_STATE_IDX
from autopilot.learning.antithetic import AntitheticData
from autopilot.learning.results import LearningResult
from autopilot.state_store import StateStore, StateStoreError

log = logging.getLogger("autopilot.records")
GAIN_RECORD = "learned_gain"
EPISODE_RECORD = "last_episode"


def jsonable(obj):
    """``obj`` with numpy arrays as lists and non-finite floats as None (strict JSON)."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def data_record(data) -> dict | None:
    """The episode's data for ``last_episode.json``: IRL's integrals whole; an output-error
    run's raw windows (hundreds of thousands of readings) by their size only."""
    if data is None:
        return None
    if isinstance(data, AntitheticData):
        return {"method": "output_error", "samples_per_window": len(data.y_plus),
                "channels": data.y_plus.shape[1], "derivative_rows": list(data.derivative_rows),
                "h_sub_s": data.h_s, "n_missing_periods": data.n_missing_steps}
    return {"delta_zz": np.asarray(data.delta_zz), "I_zz_distinct":
            np.asarray(data.I_zz_distinct), "I_zv": np.asarray(data.I_zv),
            "n_dropped": data.n_dropped}


def load_learned_gain(store: StateStore, algorithm: int, n_z: int) -> np.ndarray | None:
    """The persisted learned gain for this algorithm and size, or None."""
    rec = store.load(GAIN_RECORD)
    if rec.error:
        log.warning("learned gain not loaded: %s", rec.error)
    data = rec.data
    if not data or data.get("algorithm") != algorithm:
        return None
    K = np.array(data.get("K", []), dtype=float)
    if algorithm == 1 and K.shape == (2, n_z - 1) and np.all(np.isfinite(K)):
        # A gain learned before the learner kept the altitude: 2 x 7 on [x_p'; e] with
        # x_p = [V, alpha, theta, q, eta, eta_dot]. A zero column on h' is the same law.
        log.info("stored 2 x 7 gain (before the altitude was kept) flown with K_h' = 0")
        return np.insert(K, LEARNER_STATE_IDX.index(2), 0.0, axis=1)
    if K.shape != (2, n_z) or not np.all(np.isfinite(K)):
        # Kept on disk under another name: the next learned gain would overwrite it.
        keep = f"{GAIN_RECORD}-{K.shape[0] if K.ndim else 0}x{K.shape[-1] if K.ndim else 0}"
        try:
            store.save(keep, data)
        except StateStoreError as exc:
            log.warning("could not keep the unusable stored gain as %s: %s", keep, exc)
        log.warning("stored learned gain has shape %s (expected (2, %d)) or is not finite; "
                    "not used, kept as %s", K.shape, n_z, store.path(keep).name)
        return None
    return K


def gain_record(algorithm: int, result: LearningResult) -> dict:
    """The learned gain's record (``GAIN_RECORD``)."""
    return {
        "algorithm": algorithm, "K": np.asarray(result.K).tolist(),
        "iterations": result.iterations, "rank": result.rank,
        "n_unknowns": result.n_unknowns, "condition_number": result.condition_number,
        "residual": result.residual, "n_intervals": result.n_intervals,
        "saved_wall_time": time.time(),
    }


def episode_record(core, result: LearningResult, data, applied: bool, solve_s: float) -> dict:
    """The last episode's record (``EPISODE_RECORD``) as arrays, for ``core``'s run."""
    def arr(a):
        return None if a is None else np.asarray(a)

    s, ep = core.s, core.episode
    return {
        "algorithm": s.algorithm, "episode": core.episodes, "applied": applied,
        "accepted": result.accepted, "reason": result.reason,
        "reason_code": result.reason_code, "iterations": result.iterations,
        "rank": result.rank, "n_unknowns": result.n_unknowns,
        "condition_number": result.condition_number, "residual": result.residual,
        "K": arr(result.K), "P": arr(result.P),
        "K_history": [arr(k) for k in result.K_history],
        "P_history": [arr(p) for p in result.P_history],
        "solve_s": solve_s, "seed": ep.settings.seed if ep is not None else None,
        "method": s.method,
        "excitation_rms": s.run_excitation_rms, "band_rad_s": list(s.band_rad_s),
        "window_s": ep.settings.window_s if ep is not None else s.window_s,
        "interval_s": s.interval_s,
        "data": data_record(data),
        "details": result.details,
        "saved_wall_time": time.time(),
    }
