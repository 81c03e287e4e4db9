"""Learning on noisy sensors (issue 15): one learning run per seed and noise level.

The autopilot's core and the plant's core (the services' own code, stepped in one loop
without the bus: the same data, hundreds of times faster than real time) on the nonlinear
plant at 5 deg, the ``typical`` sensor set scaled, the autopilot's default parameters. For
each run: what happened (applied, rejected with its reason, refused to start with its
reason), the cost gap of the gain in use afterwards against the Riccati gain of plant_sim's
linearization, and the largest airspeed and dihedral excursions while exciting.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.baseline import cost_gap, load_design_model, with_model
from autopilot.core import AutopilotCore
from autopilot.parameters import ParameterStore
from autopilot.settings import control_settings
from hfa_bus import AutopilotMode, MeasurementMode, PlantModel
from hfa_harness import offline
from plant_sim.core import PlantConfig, PlantCore

SCALES = (0.0, 0.01, 0.1, 1.0)
"""Noise levels: ideal, then typical x 1/100, 1/10, 1."""
STEADY_WAIT_S = 120.0


@dataclass(frozen=True)
class LadderRun:
    scale: float
    seed: int
    outcome: str
    """``applied``, ``rejected: <reason>`` or ``refused: <reason>``."""
    gap: float
    airspeed_excursion_m_s: float
    dihedral_excursion_deg: float
    dihedral_in_excitation_deg: float = float("nan")
    """From where the excitation started, while it ran (the services' ladder; NaN when no
    excitation ran): what the excitation did, without the hold's wander before it."""
    dihedral_in_excitation_from_trim_deg: float = float("nan")
    """While the excitation ran, from the plant's trim (the services' ladder; NaN as above)."""


def steady_vehicle(scale: float, seed: int, algorithm: int = 1, overrides: dict | None = None,
                   plant_model: PlantModel = PlantModel.NONLINEAR):
    """``(core, plant, settings, model, x_trim)``: the autopilot's default parameters (with
    ``overrides``), the ``typical`` sensors at ``scale`` (``ideal`` at 0), flown from the
    plant's trim state ``x_trim`` until the core is steady (at most ``STEADY_WAIT_S``)."""
    values = ParameterStore().values()
    values["IRL_ALGO"] = algorithm
    values.update(overrides or {})
    model = load_design_model()
    settings = with_model(control_settings(values, seed=seed), model)
    core = AutopilotCore(settings)
    plant = PlantCore(PlantConfig(
        model=plant_model, sensor_set="typical" if scale > 0 else "ideal",
        sensor_scale=scale or 1.0, seed=seed,
        measurement=(MeasurementMode.FULL_STATE if algorithm == 1
                     else MeasurementMode.OUTPUT_ONLY)))
    x_trim = np.array(plant.sim.x, float)
    for _ in range(int(STEADY_WAIT_S * 100)):
        offline.step(core, plant)
        if plant.step > 100 * (settings.steady_time_s + 1) and core.steady()[0]:
            break
    return core, plant, settings, model, x_trim


def one_run(scale: float, seed: int, algorithm: int = 1, overrides: dict | None = None
            ) -> LadderRun:
    core, plant, settings, model, x_trim = steady_vehicle(scale, seed, algorithm, overrides)
    v0, eta0 = x_trim[0], x_trim[5]
    excursions = [0.0, 0.0]

    def step() -> None:
        offline.step(core, plant)
        if core.modes.mode is AutopilotMode.LEARNING:
            excursions[0] = max(excursions[0], abs(plant.sim.x[0] - v0) * 0.3048)
            excursions[1] = max(excursions[1], math.degrees(abs(plant.sim.x[5] - eta0)))

    started = core.start_learning()
    if started.accepted:
        while core.modes.mode is AutopilotMode.LEARNING:
            step()
        result = core.last_result
        outcome = ("applied" if core.run_applied else
                   f"rejected: {core.episode.reason or (result.reason if result else '')}")
    else:
        outcome = f"refused: {started.reason}"
    return LadderRun(scale, seed, outcome, float(cost_gap(model, core.gain.K, settings)),
                     *excursions)


def ladder(scales=SCALES, seeds=range(10), algorithm: int = 1,
           overrides: dict | None = None) -> list[LadderRun]:
    """``one_run`` for every scale and seed (``overrides``: parameters, e.g. IRL_METHOD)."""
    return [one_run(s, seed, algorithm, overrides) for s in scales for seed in seeds]


def summary_rows(runs: list[LadderRun]) -> list[str]:
    """Markdown table rows, one per noise level."""
    rows = []
    for scale in sorted({r.scale for r in runs}):
        rs = [r for r in runs if r.scale == scale]
        applied = [r for r in rs if r.outcome == "applied"]
        gaps = [r.gap for r in applied]
        reasons = sorted({r.outcome.split(":", 2)[0] + ": " + r.outcome.split(":", 2)[-1]
                          .strip()[:40] for r in rs if r.outcome != "applied"})
        rows.append(
            f"| {'ideal' if scale == 0 else f'typical x {scale:g}'} | {len(applied)}/{len(rs)}"
            f" | {_fmt(gaps, np.median)} | {_fmt(gaps, np.max)} | "
            f"{max(r.airspeed_excursion_m_s for r in rs):.3f} | "
            f"{max(r.dihedral_excursion_deg for r in rs):.3f} | {'; '.join(reasons)[:160]} |")
    return rows


def _fmt(values, f) -> str:
    return f"{float(f(values)):.1e}" if values else "-"
