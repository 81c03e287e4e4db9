"""Real-time factor and accuracy of the standalone nonlinear plant (issue 2).

Trajectory: 60 s from the eta = 5 deg trim with exploration-like commands
(sums of sinusoids on delta_ao, delta_ec and thrust, held at 100 Hz by a
zero-order hold, as an autopilot produces them). Rate limits are disabled so
every integrator sees the same piecewise-constant input.

- subject: ``NonlinearPlant`` (fixed-step RK4) at its default physics step;
- same-run baseline: ``scipy.integrate.solve_ivp`` RK45, rtol 1e-8, one call
  per hold interval on the same right-hand side;
- tight reference: DOP853, rtol 1e-12, one call per hold interval.

Accuracy is the worst over all samples and states of
|x_i - x_ref,i| / max_t |x_ref,i|: every state judged against its own scale.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
from scipy.integrate import solve_ivp

from bench.common import BenchRow
from plant_sim.model import state_derivative
from plant_sim.params import DEFAULT_PARAMS, ActuatorLimits
from plant_sim.simulate import DEFAULT_PHYSICS_STEP_S, NonlinearPlant
from plant_sim.trim import trim_at

DURATION_S = 60.0
HOLD_S = 0.01


def exploration_commands(u_trim: np.ndarray, n: int, seed: int = 7) -> np.ndarray:
    """ZOH command sequence: trim + sums of 12 sinusoids (0.2..30 rad/s) per channel."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * HOLD_S
    cmds = np.tile(u_trim, (n, 1))
    for ch, amp in ((0, 2.0), (2, 2e-3), (3, 2e-3)):
        w = rng.uniform(0.2, 30.0, 12)
        ph = rng.uniform(0, 2 * np.pi, 12)
        sig = np.sin(np.outer(t, w) + ph).sum(axis=1)
        cmds[:, ch] += amp * sig / np.sqrt(6.0)
    return cmds


def _segments(cmds, x0, params, method, rtol, atol):
    def rhs(t, x, u):
        return state_derivative(x, u, params)

    xs = [np.array(x0, dtype=float)]
    x = xs[0]
    for k, u in enumerate(cmds):
        sol = solve_ivp(rhs, (k * HOLD_S, (k + 1) * HOLD_S), x, method=method, rtol=rtol,
                        atol=atol, args=(u,))
        x = sol.y[:, -1]
        xs.append(x)
    return np.array(xs)


def _plant_run(cmds, x0, params, dt):
    p = NonlinearPlant(x0, cmds[0], params, physics_step_s=dt)
    xs = [p.x]
    for u in cmds:
        p.set_command(u)
        p.advance(HOLD_S)
        xs.append(p.x)
    return np.array(xs)


def relative_error(xs: np.ndarray, ref: np.ndarray, x_trim: np.ndarray) -> tuple[float, float]:
    """(state-relative, deviation-relative) worst errors, see module docstring."""
    scale = np.max(np.abs(ref), axis=0)
    dev_scale = np.max(np.abs(ref - x_trim), axis=0)
    err = np.abs(xs - ref)
    state_rel = float(np.max(err / np.where(scale > 0, scale, 1.0)))
    dev_rel = float(np.max(err / np.where(dev_scale > 0, dev_scale, 1.0)))
    return state_rel, dev_rel


def run() -> list[BenchRow]:
    tp = trim_at(math.radians(5.0))
    inf = float("inf")
    params = replace(DEFAULT_PARAMS, actuators=ActuatorLimits(rate=(inf,) * 5))
    n = round(DURATION_S / HOLD_S)
    cmds = exploration_commands(tp.u, n)
    atol = np.array([1e-12, 1e-14, 1e-10, 1e-14, 1e-14, 1e-14, 1e-14])

    ref = _segments(cmds, tp.x, params, "DOP853", 1e-12, atol)
    t0 = time.perf_counter()
    base = _segments(cmds, tp.x, params, "RK45", 1e-8, atol * 1e4)
    t_base = time.perf_counter() - t0
    rows = []
    for dt in (DEFAULT_PHYSICS_STEP_S, 0.005, 0.01):
        _plant_run(cmds[:5], tp.x, params, dt)  # warm-up: numba compiles (or loads) once
        t0 = time.perf_counter()
        xs = _plant_run(cmds, tp.x, params, dt)
        t_plant = time.perf_counter() - t0
        rel, dev = relative_error(xs, ref, tp.x)
        tag = "default" if dt == DEFAULT_PHYSICS_STEP_S else "option"
        rows.append(BenchRow(
            f"plant RK4 {dt * 1e3:g} ms ({tag}): real-time factor", DURATION_S / t_plant, "x",
            "solve_ivp RK45 rtol1e-8 RTF", DURATION_S / t_base, t_base / t_plant,
            goal=">= 200x at 1e-6 rel (default step)",
            note=f"error {rel:.1e} rel state, {dev:.1e} rel deviation"))
    rel_b, dev_b = relative_error(base, ref, tp.x)
    rows.append(BenchRow("solve_ivp RK45 rtol 1e-8 (baseline) error", rel_b, "rel",
                         note=f"{dev_b:.1e} rel deviation"))
    return rows
