"""Learning campaigns driven over MAVLink against running services (tests, soak, studies, report).

- :func:`learn` asks for one learning run (``MAV_CMD_USER_1``) and, while the autopilot
  refuses because it is not steady yet, asks again every few simulated seconds;
- :func:`repeated_learning` runs ``n`` of them in a row, each from the gain in use;
- :func:`continuation` walks the trim dihedral in flight (``SIM_ETA_DEG``, forwarded to
  the plant as ``SimControl SET_ETA``) and learns at every step, model-free.

Each run is judged against the model the AUTOPILOT never sees: plant_sim's linearization at
the dihedral flown (:class:`Judge`). Every wait is bounded in simulated and wall time.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pymavlink import mavutil

from autopilot.baseline import (
    DesignModelData,
    LinearModel,
    cost_gap,
    load_design_model,
    with_model,
)
from autopilot.gains import start_gain
from autopilot.parameters import N_AUG_STATES, N_INPUTS, ParameterStore, gain_name
from autopilot.settings import ControlSettings, control_settings
from hfa_harness.system import Gcs, Observer, wait_for
from plant_sim.linearize import design_model

CMD_LEARN = mavutil.mavlink.MAV_CMD_USER_1
RETRY_SIM_S = 2.0
"""How long (simulated) to wait before asking again after a "not steady" refusal."""


@dataclass
class Run:
    """One learning run as a ground station sees it, and its judgement."""

    index: int
    eta_deg: float
    applied: bool
    text: str
    """The autopilot's last words on it (STATUSTEXT): reason of a rejection."""
    gap_before: float
    gap_after: float
    gain_changed: bool
    waited_sim_s: float
    """Simulated time spent waiting for steady flight before the run started."""
    K: list = field(repr=False, default_factory=list)


class Judge:
    """Cost gaps of gains against plant_sim's linearization at a dihedral (not the
    autopilot's model: it has only the packaged 5 deg one)."""

    def __init__(self, values: dict | None = None, algorithm: int = 1):
        values = dict(values or ParameterStore().values())
        values["IRL_ALGO"] = algorithm
        self.settings: ControlSettings = control_settings(values)
        self._models: dict[float, DesignModelData] = {}
        self._start: np.ndarray | None = None

    def model(self, eta_deg: float) -> DesignModelData:
        key = round(float(eta_deg), 6)
        if key not in self._models:
            dm = design_model(math.radians(key))
            A, B, C = dm.control_model
            self._models[key] = DesignModelData(LinearModel(A, B, C),
                                                LinearModel(dm.A, dm.B, dm.C), key)
        return self._models[key]

    def gap(self, K, eta_deg: float) -> float:
        return float(cost_gap(self.model(eta_deg), np.asarray(K, float), self.settings))

    def start_gain(self) -> np.ndarray:
        """The gain a fresh autopilot of this algorithm flies (its packaged 5 deg model's
        factory gain), computed once."""
        if self._start is None:
            self._start = start_gain(with_model(self.settings, load_design_model()))[0]
        return self._start


def read_gain(gcs: Gcs) -> np.ndarray:
    """The learned gain shown in ``IRL_K*`` (2 x 8)."""
    return np.array([[gcs.get_param(gain_name(i, j)) for j in range(N_AUG_STATES)]
                     for i in range(N_INPUTS)])


def stored_gain(state_dir: Path) -> np.ndarray | None:
    """The learned gain in the autopilot's state directory (Algorithm 2's 2 x 19 K_bar)."""
    try:
        return np.array(json.loads((state_dir / "learned_gain.json").read_text())["K"])
    except (OSError, ValueError, KeyError):
        return None


def learn(gcs: Gcs, obs: Observer, *, max_wait_sim_s: float = 900.0,
          run_timeout_s: float = 600.0):
    """One learning run: ``(final ack, the run's last STATUSTEXT, simulated wait)``.

    A "not steady" refusal is answered by waiting ``RETRY_SIM_S`` of simulated time and
    asking again, for at most ``max_wait_sim_s``; any other refusal is returned as it is.
    """
    t0 = obs.sim_time()
    while True:
        gcs.texts.clear()
        ack = gcs.command(CMD_LEARN, timeout_s=run_timeout_s)
        text = gcs.texts[-1] if gcs.texts else ""
        waited = obs.sim_time() - t0
        refused_unsteady = (ack.result == mavutil.mavlink.MAV_RESULT_DENIED
                            and "not steady" in " ".join(gcs.texts))
        if not refused_unsteady or waited >= max_wait_sim_s:
            return ack, text, waited
        obs.wait_sim_time(obs.sim_time() + RETRY_SIM_S, timeout_s=60)


def _one_run(gcs, obs, judge, index, eta_deg, K_before, state_dir, algorithm,
             max_wait_sim_s) -> Run:
    ack, text, waited = learn(gcs, obs, max_wait_sim_s=max_wait_sim_s)
    applied = ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
    K_after = read_gain(gcs) if algorithm == 1 else stored_gain(state_dir)
    if K_after is None:  # nothing learned yet: the gain in use is still the start gain
        K_after = K_before
    changed = not np.array_equal(np.asarray(K_after), np.asarray(K_before))
    return Run(index, eta_deg, applied, text, judge.gap(K_before, eta_deg),
               judge.gap(K_after, eta_deg), changed, waited, np.asarray(K_after).tolist())


def repeated_learning(gcs: Gcs, obs: Observer, n_runs: int, K_start, *, eta_deg: float = 5.0,
                      judge: Judge | None = None, state_dir: Path | None = None,
                      algorithm: int = 1, on_run=None) -> list[Run]:
    """``n_runs`` learning runs in a row at ``eta_deg``, each from the gain in use."""
    judge = judge or Judge(algorithm=algorithm)
    runs: list[Run] = []
    K = np.asarray(K_start, float)
    for i in range(n_runs):
        run = _one_run(gcs, obs, judge, i, eta_deg, K, state_dir, algorithm, 900.0)
        runs.append(run)
        K = np.asarray(run.K, float)
        if on_run is not None:
            on_run(run)
    return runs


def move_trim(gcs: Gcs, obs: Observer, eta_deg: float, timeout_s: float = 300.0) -> None:
    """Set ``SIM_ETA_DEG`` over MAVLink and wait until the plant reports the new trim."""
    gcs.texts.clear()
    gcs.set_param("SIM_ETA_DEG", eta_deg)
    try:
        def there() -> bool:
            gcs.poll_texts()  # what the autopilot says meanwhile, for the post-mortem
            return (obs.plant is not None
                    and abs(math.degrees(obs.plant.eta0_rad) - eta_deg) < 1e-6)

        wait_for(there, timeout_s, f"the plant at the {eta_deg} deg trim")
    except AssertionError as exc:  # what the autopilot said about it, for the post-mortem
        raise AssertionError(f"{exc}; autopilot said: {list(gcs.texts)}") from None


def continuation(gcs: Gcs, obs: Observer, etas_deg, K_start, *, judge: Judge | None = None,
                 on_run=None) -> list[Run]:
    """Walk the trim dihedral through ``etas_deg`` in flight, learning at each (the first
    dihedral is where the plant already is)."""
    judge = judge or Judge()
    runs: list[Run] = []
    K = np.asarray(K_start, float)
    for i, eta in enumerate(etas_deg):
        if i:
            move_trim(gcs, obs, float(eta))
        run = _one_run(gcs, obs, judge, i, float(eta), K, None, 1, 1500.0)
        runs.append(run)
        K = np.asarray(run.K, float)
        if on_run is not None:
            on_run(run)
    return runs


def summary(runs: list[Run]) -> str:
    gaps = np.array([r.gap_after for r in runs])
    rejected = sum(not r.applied for r in runs)
    return (f"{len(runs)} runs: gap after median {np.median(gaps):.2e}, worst "
            f"{np.max(gaps):.2e}; {rejected} rejected; steady waits median "
            f"{np.median([r.waited_sim_s for r in runs]):.0f} s, worst "
            f"{max(r.waited_sim_s for r in runs):.0f} s (simulated)")
