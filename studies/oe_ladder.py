"""The noise ladder for output error on antithetic windows (issue 15), offline.

One vehicle per seed (the autopilot's core and the plant's core in one loop, as
``studies.noise_ladder``: nonlinear plant at 5 deg, the ``typical`` sensors scaled, default
parameters otherwise) flies, from steady flight: a window with the autopilot's excitation
``+w`` (its multisine at ``--rms``), ``--gap`` seconds without excitation, and a window with
``-w``. The readings of both windows (every physics sub-sample of the states and of the
accelerometer and vertical-speed sensors) and the actuators' positions give the odd part,
``autopilot.learning.output_error`` fits ``x' = A x + B u`` to it from a start model (the
packaged 5 deg model with every entry off by ``--start-error`` rms, seeded: a model known
to a few percent, not the answer), and the LQR-PI of the fit (the autopilot's weights) is
judged against plant_sim's linearization (``campaigns.Judge``).

Printed per seed: the cost gap, the gap the fit's own covariance predicts (90th percentile
over models drawn from it: confidence from the data, not from the plant), the iterations,
and the excursions of the true airspeed and dihedral from trim over both windows.

``python -m studies.oe_ladder --scales 0.01 0.1 --seeds 10`` (about 30 s a seed).
"""

from __future__ import annotations

import argparse
import math
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from autopilot.learning.augmented import augment, lqr_pi, relative_cost_gap  # noqa: E402
from autopilot.learning.output_error import fit_output_error, odd_part  # noqa: E402
from hfa_bus import AutopilotMode, PlantModel  # noqa: E402
from hfa_harness import offline  # noqa: E402
from hfa_harness.campaigns import Judge  # noqa: E402
from plant_sim.boundary import STATE_TO_SI  # noqa: E402
from plant_sim.linearize import DESIGN_INPUT_IDX  # noqa: E402
from plant_sim.sensors import TYPICAL  # noqa: E402
from studies import noise_ladder  # noqa: E402
from studies.noise_crb import DYNAMIC_ROWS, gap_draws, measured_channels  # noqa: E402

DERIVATIVE_ROWS = (0, 2)
"""V' (accelerometer) and h' (vertical speed): the derivatives ``typical`` measures itself."""


def fly_pair(scale: float, seed: int, rms: float, window_s: float, gap_s: float,
             plant_model: PlantModel = PlantModel.NONLINEAR) -> dict:
    """Readings and inputs of the +w and -w windows of one flight (module docstring)."""
    core, plant, settings, model, x_trim = noise_ladder.steady_vehicle(
        scale, seed, 1, {"EXC_RMS": rms, "IRL_WINDOW": 2 * window_s + gap_s + 1.0},
        plant_model)
    if not core.start_learning().accepted:
        raise RuntimeError("learning did not start (not steady)")
    ep = core.episode
    w = ep.excitation
    t_minus = window_s + gap_s

    def exploration(t):  # +w, nothing, -w (the episode's clock)
        s = t - ep.t0_s
        if s < window_s:
            return w(s)
        if t_minus <= s < t_minus + window_s:
            return -w(s - t_minus)
        return np.zeros(w.n_channels)

    ep.exploration = exploration
    period = plant.config.sensor_period_s
    n_sub = round(period / plant.config.physics_step_s)
    steps = round(window_s / period)
    cols = list(range(7)) + [7 + i for i in DERIVATIVE_ROWS]
    inputs = list(DESIGN_INPUT_IDX)
    out = {}
    dv = deta = 0.0
    for label, skip in (("plus", 0), ("minus", round(gap_s / period))):
        for _ in range(skip):
            offline.advance(core, plant)
        ys, us = [], []
        pos_prev = plant.sim.actuators.position[inputs].copy()
        for _ in range(steps):
            offline.advance(core, plant)
            pos = plant.sim.actuators.position[inputs].copy()
            # the actuators ramp each command over the period: linear between sub-samples
            us.append(pos_prev + np.outer(np.arange(1, n_sub + 1) / n_sub, pos - pos_prev))
            ys.append(plant._measure()[:, cols])
            pos_prev = pos
            dv = max(dv, abs(plant.sim.x[0] - x_trim[0]) * STATE_TO_SI[0])
            deta = max(deta, abs(plant.sim.x[5] - x_trim[5]))
        out[label] = (np.concatenate(ys), np.concatenate(us))
    if core.modes.mode is not AutopilotMode.LEARNING:
        raise RuntimeError(f"the episode ended before both windows: {core.events[-1:]}")
    return dict(plus=out["plus"], minus=out["minus"], model=model, settings=settings,
                h=plant.config.physics_step_s, dv_m_s=dv, deta_deg=math.degrees(deta))


def predicted_gap_p90(fit, model, settings, draws: int = 30, seed: int = 0) -> float:
    """The 90th percentile of the cost gap, on the FITTED model, of the LQR-PI gains of
    models drawn from the fit's covariance: how far the data leave the gain uncertain."""
    cov = fit.covariance
    if not np.all(np.isfinite(cov)):
        return math.inf
    w, V = np.linalg.eigh(cov)
    Q, R = np.diag(settings.q_diag), np.diag(settings.r_diag)
    fitted = augment(fit.A, fit.B, model.control.C)
    gaps = gap_draws(fit.A, fit.B, model.control.C, V * np.sqrt(np.clip(w, 0.0, None)), Q, R,
                     lambda K: relative_cost_gap(fitted, K, Q, R), draws=draws, seed=seed)
    return float(gaps[int(0.9 * draws)])


def one_seed(scale: float, seed: int, rms: float, window_s: float, gap_s: float,
             start_error: float, judge: Judge,
             plant_model: PlantModel = PlantModel.NONLINEAR) -> dict:
    """One flight, its fit and the fit's gain judged (module docstring)."""
    t0 = time.monotonic()
    d = fly_pair(scale, seed, rms, window_s, gap_s, plant_model)
    y, u = odd_part(*d["plus"], *d["minus"])
    _, std = measured_channels(TYPICAL.scaled(scale if scale > 0 else 0.01))
    c = d["model"].control
    rng = np.random.default_rng(1000 + seed)
    A0 = c.A * (1 + start_error * rng.standard_normal(c.A.shape))
    B0 = c.B * (1 + start_error * rng.standard_normal(c.B.shape))
    known = [i for i in range(c.A.shape[0]) if i not in DYNAMIC_ROWS]
    A0[known], B0[known] = c.A[known], c.B[known]  # the kinematics are given
    fit = fit_output_error(y, u, A0, B0, rows=DYNAMIC_ROWS,
                           derivative_rows=DERIVATIVE_ROWS, std=std / math.sqrt(2),
                           h=d["h"])
    s = d["settings"]
    try:
        K, _ = lqr_pi(augment(fit.A, fit.B, c.C), np.diag(s.q_diag), np.diag(s.r_diag))
        gap = judge.gap(K, 5.0)
    except (ValueError, np.linalg.LinAlgError):
        gap = math.inf
    return dict(seed=seed, gap=gap, p90=predicted_gap_p90(fit, d["model"], s),
                iterations=fit.iterations, reason=fit.reason, dv=d["dv_m_s"],
                deta=d["deta_deg"], took=time.monotonic() - t0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.oe_ladder", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scales", type=float, nargs="+", default=[0.01, 0.1])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--rms", type=float, default=1e-3, help="excitation rms (rad/s)")
    ap.add_argument("--window", type=float, default=120.0, help="each window (s)")
    ap.add_argument("--gap", type=float, default=30.0, help="between the windows (s)")
    ap.add_argument("--start-error", type=float, default=0.05,
                    help="rms relative error of the start model's entries")
    a = ap.parse_args(argv)
    if not all(0 <= s <= 10 and math.isfinite(s) for s in a.scales):
        ap.error("--scales: each in [0, 10] (0: ideal sensors)")
    if not 1 <= a.seeds <= 100:
        ap.error("--seeds must be in [1, 100]")
    if not 0 < a.rms <= 0.01:
        ap.error("--rms must be in (0, 0.01] rad/s")
    if not 5 <= a.window <= 600 or not 0 <= a.gap <= 600:
        ap.error("--window must be in [5, 600] s and --gap in [0, 600] s")
    if not 0 <= a.start_error <= 0.5:
        ap.error("--start-error must be in [0, 0.5]")
    judge = Judge()
    print("| sensors | seed | cost gap | predicted (90th pct) | iterations | excursion V (m/s), "
          "dihedral (deg) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for scale in a.scales:
        gaps = []
        for seed in range(a.seeds):
            sensors = "ideal" if scale == 0 else f"typical x {scale:g}"
            try:
                r = one_seed(scale, seed, a.rms, a.window, a.gap, a.start_error, judge)
            except RuntimeError as exc:  # the core's own stop (not steady, excursion)
                print(f"| {sensors} | {seed} | not flown: {exc} | | | |", flush=True)
                continue
            gaps.append(r["gap"])
            note = f" ({r['reason']})" if r["reason"] else ""
            print(f"| {sensors} | {seed} | {r['gap']:.2g}{note} | {r['p90']:.2g} | "
                  f"{r['iterations']} | {r['dv']:.4f}, {r['deta']:.3f} |", flush=True)
        g = np.array(gaps or [math.inf])
        print(f"| {sensors} | {len(gaps)} fitted | median {np.median(g):.2g}, worst "
              f"{np.max(g):.2g} | | | |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
