"""``make report`` (``python -m report``): the seed paper reproduced into ``reports/``.

Everything comes from a run of the real services (the nonlinear plant and the autopilot as
two processes over zenoh, lockstep, driven over MAVLink like a user would), except the
trim/pole sweep, which is plant_sim's own analysis, and the Riccati answers the learned
gains are judged against (scipy on plant_sim's linearization). Nothing is typed in: every
number in ``reports/README.md`` is computed here.

Sections: the dihedral sweep (paper Figs. 3-4); the paper's K0 = 0 refused; Algorithm 1
learning on the nonlinear plant by the paper's protocol from K0 (Figs. 7-10: learning data,
tracking error, P_i and K_i); tracking with the learned gain and with the model-based
baseline (Figs. 11 and 18); repeated learning from the gain in use (the gap after each of
50 runs, and solve times: Fig. 17); the envelope learned in flight, 0 -> 20 deg, with the
open-loop poles against the learned closed-loop poles (extends Figs. 3-4); Algorithm 2;
the learned K against K_lqr (the paper's Appendix B).
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np
from pymavlink import mavutil

from autopilot.baseline import factory_gain, load_design_model
from autopilot.learning.augmented import augment, lqr_pi, relative_cost_gap
from autopilot.parameters import ParameterStore
from autopilot.settings import control_settings
from hfa_bus import AutopilotMode
from hfa_bus.units import FT_TO_M, M_TO_FT
from hfa_harness.campaigns import continuation, learn, read_gain, repeated_learning, summary
from hfa_harness.system import Gcs, Observer, flying_system, wait_for
from plant_sim.linearize import design_model
from plant_sim.plots import plot_sweep
from plant_sim.sweep import parse_eta_range_deg, sweep
from report.algorithm2 import algorithm2_sections

OUT = Path(__file__).resolve().parents[1] / "reports"
INSTANCE = 108  # MAVLink instance of the report run (ports apart from the tests')
N_REPEATS = 50  # the paper's Fig. 17 uses 50 runs
STEP_FT_S = 5.0
ENVELOPE_DEG = tuple(range(0, 21))
PAPER_PROTOCOL = {"IRL_FROM_K0": 1, "IRL_REFINE": 0, "IRL_WINDOW": 41.6, "EXC_RMS": 1e-8}
"""The paper's Algorithm 1 from K0 (a small excitation over a long window:
docs/learning/algorithm1.md)."""


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _gain(gcs: Gcs) -> np.ndarray:
    return read_gain(gcs)


def _learn(gcs: Gcs, state_dir: Path, obs: Observer) -> dict:
    """One learning run (waiting for steady flight); the episode record it left."""
    ack, text, _ = learn(gcs, obs)
    record = json.loads((state_dir / "last_episode.json").read_text())
    record["ack"] = int(ack.result)
    record["text"] = text
    return record


def _set_params(gcs: Gcs, values: dict) -> dict:
    """Set parameters over MAVLink; return their previous values."""
    old = {name: gcs.get_param(name) for name in values}
    for name, value in values.items():
        gcs.set_param(name, value)
    return old


def _step(gcs: Gcs, obs: Observer, to_ft_s: float, hold_s: float = 30.0):
    ack = gcs.command(mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, to_ft_s * FT_TO_M, -1)
    if ack.result != mavutil.mavlink.MAV_RESULT_ACCEPTED:
        raise RuntimeError(f"setpoint {to_ft_s} ft/s refused")
    t0 = obs.sim_time()
    obs.wait_sim_time(t0 + hold_s, timeout_s=120)
    rows = [r for r in list(obs.rows) if t0 <= r.time_ns * 1e-9 <= t0 + hold_s]
    t = np.array([r.time_ns * 1e-9 for r in rows]) - t0
    v = np.array([r.airspeed_m_s for r in rows]) * M_TO_FT
    surfaces = np.array([[r.delta_ao_rad, r.delta_ec_rad] for r in rows])
    return t, v, surfaces


def _num(value, spec: str) -> str:
    """``value`` formatted, or 'n/a' where the record holds null (a non-finite value)."""
    return "n/a" if value is None else format(value, spec)


def _spread(values, spec: str, unit: str) -> str:
    """'median X, worst Y' of ``values`` (or a note that there were none)."""
    if not values:
        return "n/a (no episode in this set)"
    return (f"median {format(float(np.median(values)), spec)}{unit}, worst "
            f"{format(float(np.max(values)), spec)}{unit}")


def _metrics(t, v, target):
    e = v - target
    outside = np.nonzero(np.abs(e) > 0.1)[0]
    settle = float(t[outside[-1]]) if len(outside) else 0.0
    return settle, float(np.trapezoid(np.abs(e), t))


def linear_plant_learning(tmp: Path) -> tuple[float, float, dict]:
    """One learning run on the LINEAR plant (plant_sim's linearization) through the same
    services: (gain error to K_lqr, cost gap, episode record)."""
    dm = design_model(math.radians(5.0))
    system = augment(*dm.control_model)
    Q, R = autopilot_weights()
    K_lqr, _ = lqr_pi(system, Q, R)
    with flying_system(tmp, tmp / "state-linear", INSTANCE,
                       plant_args=("--sync", "lockstep", "--model", "linear")) as (svc, obs,
                                                                                   gcs):
        rec = _learn(gcs, svc.state_dir, obs)
        K = _gain(gcs)
    return (float(np.linalg.norm(K - K_lqr) / np.linalg.norm(K_lqr)),
            relative_cost_gap(system, K, Q, R), rec)


Z_BAR_NAMES = ([f"zu{i}{k}'" for i in range(2) for k in range(6)]
               + [f"zy{k}'" for k in range(6)] + ["e"])


def _diag(M) -> str:
    return ", ".join(f"{v:g}" for v in np.diag(M))


def autopilot_weights():
    """(Q, R) of the autopilot's default parameters: what it learns and flies."""
    s = control_settings(ParameterStore().values())
    return np.diag(s.q_diag), np.diag(s.r_diag)


def paper_excitation(gcs: Gcs, obs: Observer, state_dir: Path, system, Q, R) -> list[str]:
    """The paper's eq. (38) excitation asked of the real autopilot, then the largest it
    accepts: Markdown lines with what happened."""
    amplitude = 1000.0 * math.sqrt(200 / 2)  # rms of 1000 sum_200 sin(w_i t)
    refused = gcs.set_param("EXC_RMS", amplitude)
    old = gcs.get_param("EXC_RMS")
    top = max(d.maximum for d in ParameterStore().definitions if d.name == "EXC_RMS")
    gcs.set_param("EXC_RMS", top)
    rec = _learn(gcs, state_dir, obs)
    gap = relative_cost_gap(system, _gain(gcs), Q, R)
    gcs.set_param("EXC_RMS", old)
    return [f"- **The excitation amplitude** (eq. (38): 1000 sum of 200 sines, rms "
            f"{amplitude:.0f} rad/s on the control rate): EXC_RMS = {amplitude:.0f} is refused "
            f"by the parameter bounds (the value stays {refused:g}); at the largest accepted, "
            f"{top:g} rad/s, an Algorithm 1 episode gives: accepted = {rec['accepted']}"
            + (f", reason *{rec['reason']}*" if not rec['accepted'] else "")
            + f"; the gain flying afterwards has a cost gap of {gap:.2e}. The learning error "
            "grows with the excitation (the plant's nonlinearity); the default is "
            f"{old:g} rad/s."]


def _fig17(out: Path, plt, solve1, gaps1, solve2, gaps2) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), layout="constrained")
    axes[0].plot(solve1, "o", label="Algorithm 1")
    axes[0].plot(solve2, "s", label="Algorithm 2")
    axes[0].set_title(f"Fig. 17: solve time per run ({len(solve1)} and {len(solve2)} runs)")
    axes[0].set_ylabel("ms")
    axes[0].set_xlabel("run")
    axes[0].legend()
    axes[1].semilogy(gaps1, "o", label="Algorithm 1")
    axes[1].semilogy(gaps2, "s", label="Algorithm 2")
    axes[1].set_title("repeated learning: cost gap of the gain in use after each run")
    axes[1].set_xlabel("run (each from the gain in use)")
    axes[1].legend()
    for ax in axes:
        ax.grid(True, which="both")
    fig.savefig(out / "fig17_repeats.png", dpi=110)
    plt.close(fig)


def _fig_envelope(out: Path, plt, runs, Q, R) -> tuple[list[float], list[float]]:
    """Gap against dihedral, and open-loop poles against the learned closed-loop poles.
    Returns the open-loop and closed-loop largest real parts per dihedral."""
    etas = [r.eta_deg for r in runs]
    ol_max, cl_max = [], []
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.8), layout="constrained")
    cmap = plt.get_cmap("viridis")
    for r in runs:
        dm = design_model(math.radians(r.eta_deg))
        A, B, C = dm.control_model
        s = augment(A, B, C)
        ol = np.linalg.eigvals(dm.A)  # the paper's Figs. 3-4: the 6-state design model
        cl = np.linalg.eigvals(s.A - s.B @ np.asarray(r.K))
        ol_max.append(float(np.max(ol.real)))
        cl_max.append(float(np.max(cl.real)))
        c = cmap(r.eta_deg / max(max(etas), 1.0))
        axes[2].plot(ol.real, ol.imag, "x", color=c, ms=5)
        axes[2].plot(cl.real, cl.imag, "o", color=c, ms=3, mfc="none")
    axes[0].semilogy(etas, [max(r.gap_after, 1e-16) for r in runs], "o-", label="after")
    axes[0].semilogy(etas, [r.gap_before for r in runs], "s--", label="before (gain from "
                     "the previous dihedral)")
    axes[0].set_title("cost gap of the learned gain at each dihedral")
    axes[0].set_xlabel("trim dihedral (deg)")
    axes[0].legend(fontsize=8)
    axes[1].plot(etas, ol_max, "x-", label="open loop (design model)")
    axes[1].plot(etas, cl_max, "o-", label="closed loop, learned gain")
    axes[1].axhline(0.0, color="k", lw=0.6)
    axes[1].set_title("largest real part of the poles")
    axes[1].set_xlabel("trim dihedral (deg)")
    axes[1].legend(fontsize=8)
    axes[2].set_xlim(-12, 1)
    axes[2].set_title("poles: x open loop, o learned closed loop (colour: dihedral)")
    axes[2].set_xlabel("real part (1/s)")
    axes[2].set_ylabel("imaginary part (rad/s)")
    for ax in axes:
        ax.grid(True, which="both")
    fig.savefig(out / "fig03_04_envelope_learned.png", dpi=110)
    plt.close(fig)
    return ol_max, cl_max


OE_SCALES = (0.01, 0.1, 1.0)


def noise_section(seeds, scales, limits_seeds=range(3), limits_rms=(3e-4, 1e-3, 2e-3),
                  oe_seeds=range(10), oe_scales=OE_SCALES, oe_window_s: float | None = None
                  ) -> list[str]:
    """The noise ladder (issue 15) for both algorithms, the same ladder for output error
    (IRL_METHOD 1, ``oe_window_s`` its windows, the parameter's default if None), then what
    three estimators make of a noisy window on the linear plant (``studies.noise_limits``):
    Markdown lines."""
    from studies import noise_limits
    from studies.noise_ladder import ladder, summary_rows

    lines = ["## Learning on noisy sensors", "",
             "The autopilot core and the plant core (the services' code, one loop, no bus), "
             "nonlinear plant at 5 deg, the `typical` sensor set scaled, default parameters, "
             f"one run per seed ({len(seeds)} seeds per row) from the start gain. Cost gap of "
             "the gain in use after an applied run; excursions of the true state from trim "
             "while exciting; the reasons of the others. docs/learning/noisy-sensors.md "
             "says why the noisy rows are rejected.", ""]
    head = ("| sensors | applied | gap median | gap worst | airspeed excursion (m/s) | "
            "dihedral excursion (deg) | refused / rejected: reasons |\n"
            "| --- | --- | --- | --- | --- | --- | --- |")
    for algorithm in (1, 2):
        runs = ladder(scales, seeds, algorithm)
        what = " (V and the actuators only)" if algorithm == 2 else ""
        lines += [f"Algorithm {algorithm}{what}:", "", head, *summary_rows(runs), ""]
    if oe_seeds and oe_scales:
        overrides = {"IRL_METHOD": 1}
        if oe_window_s is not None:
            overrides["OE_WINDOW"] = oe_window_s
        runs = ladder(oe_scales, oe_seeds, 1, overrides)
        window = oe_window_s or ParameterStore().get("OE_WINDOW")
        lines += [f"Output error on antithetic windows (`IRL_METHOD 1`, Algorithm 1's gain; "
                  f"+w, {ParameterStore().get('OE_GAP'):g} s quiet, -w, {window:g} s each, "
                  f"{ParameterStore().get('OE_EXC_RMS'):g} rad/s; autopilot/learning/"
                  "antithetic.py): the same ladder, excursions while the run flies:", "", head,
                  *summary_rows(runs), ""]
    if limits_seeds and limits_rms:
        lines += ["What the noisy data can give, on plant_sim's LINEAR plant (no nonlinearity), "
                  "1/100 of the typical noise, window 120 s: Algorithm 1, eq. (26) with "
                  "instrumental variables, and a fitted z' = A z + B v with the same instruments "
                  "then its LQR-PI (`python -m studies.noise_limits`). Cost gap of each gain:", "",
                  *noise_limits.table((0.01,), limits_rms, limits_seeds), ""]
    return lines


def run(out: Path = OUT, n_repeats: int = N_REPEATS, envelope_deg=ENVELOPE_DEG,
        noise_seeds=range(10), noise_scales=None, limits_seeds=range(3),
        limits_rms=(3e-4, 1e-3, 2e-3), oe_seeds=range(10), oe_scales=OE_SCALES,
        oe_window_s: float | None = None) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    plt = _plt()
    Qw, Rw = autopilot_weights()
    lines = ["# HFA SITL: reproduction of the seed paper", "",
             f"Generated by `make report` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
             " from a run of the services (nonlinear plant and autopilot over zenoh, lockstep, "
             f"driven over MAVLink). Eta = 5 deg, Q = diag({_diag(Qw)}) on z = [V', alpha', "
             f"h', theta', q', eta', eta_dot', e], R = diag({_diag(Rw)}): the autopilot's "
             "default parameters (the paper's Table 2 is missing from our copy). Unlike the "
             "paper, the learner keeps the altitude (its z entry is the climb rate h'): "
             "without it repeated learning drifts (docs/learning/algorithm1.md).", ""]

    # -- Figs. 3-4: trim and poles against the dihedral (plant_sim's analysis) ------------
    result = sweep(parse_eta_range_deg("0:40:1"))
    plot_sweep(result, str(out / "fig03_04_sweep.png"))
    first = math.degrees(result.first_unstable_eta_rad)
    lines += ["## Trim and stability against dihedral (Figs. 3-4)", "",
              "![sweep](fig03_04_sweep.png)", "",
              f"Trims exist for every eta in 0..40 deg; the first unstable dihedral is "
              f"{first:.3f} deg (bisection; the paper: 'an unstable pole begins to appear at "
              f"eta = 11 deg').", ""]

    dm = design_model(math.radians(5.0))
    system = augment(*dm.control_model)
    Q, R = autopilot_weights()
    K_lqr, _ = lqr_pi(system, Q, R)
    K_factory = factory_gain(load_design_model())

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        with flying_system(tmp, tmp / "state", INSTANCE,
                           plant_args=("--sync", "lockstep")) as (svc, obs, gcs):
            # -- the paper's K0 = 0 (Remark 11) through the real autopilot --------------
            zero_k0 = {"IRL_K0_I0": 0.0, "IRL_K0_I1": 0.0, "IRL_K0_H0": 0.0, "IRL_K0_H1": 0.0}
            old = _set_params(gcs, {**zero_k0, "IRL_FROM_K0": 1})
            zero = _learn(gcs, svc.state_dir, obs)
            _set_params(gcs, old)
            lines += ["## The paper's initial gain K0 = 0", "",
                      f"Learning from K0 = 0 on the real autopilot: accepted = "
                      f"{zero['accepted']}, reason: *{zero['reason']}*. The augmented "
                      "system has an integrator eigenvalue at 0, so K0 = 0 is not a "
                      "stabilizing policy (docs/theory/irl.md section 1). The paper's protocol "
                      "starts "
                      "from K0 = integral action on e plus climb-rate damping on h' "
                      f"([{old['IRL_K0_I0']:g}, {old['IRL_K0_I1']:g}] rad/ft and "
                      f"[{old['IRL_K0_H0']:g}, {old['IRL_K0_H1']:g}] rad/ft); a fresh vehicle "
                      "flies its factory gain and learns from the gain in use.", ""]

            # -- Algorithm 1, the paper's protocol: one episode from K0 -----------------
            old = _set_params(gcs, PAPER_PROTOCOL)
            t_learn = obs.sim_time()
            rec = _learn(gcs, svc.state_dir, obs)
            print("episode record:", {k: v for k, v in rec.items()
                                      if k not in ("data", "K_history", "P_history", "P")})
            obs.wait_sim_time(obs.sim_time() + 2.0, 60)
            rows = [r for r in list(obs.rows) if r.time_ns * 1e-9 >= t_learn - 1.0]
            t = np.array([r.time_ns * 1e-9 for r in rows]) - t_learn
            zd = np.array([[r.d_airspeed_m_s2 * M_TO_FT, r.d_alpha_rad_s,
                            r.d_altitude_m_s * M_TO_FT, r.d_theta_rad_s, r.d_q_rad_s2,
                            r.d_eta_rad_s, r.d_eta_dot_rad_s2] for r in rows])
            err = np.array([r.airspeed_m_s * M_TO_FT - 68.0 for r in rows])
            fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True, layout="constrained")
            names = ["V' (ft/s^2)", "alpha' (rad/s)", "h' (ft/s)", "theta' (rad/s)",
                     "q' (rad/s^2)", "eta' (rad/s)", "eta_dot' (rad/s^2)"]
            for i, n in enumerate(names):
                axes[0].plot(t, zd[:, i] / max(np.max(np.abs(zd[:, i])), 1e-30), label=n, lw=0.8)
            axes[0].set_ylabel("z = x_c' (each / its max)")
            axes[0].set_title("Fig. 7: derivative of the state during learning (Algorithm 1)")
            axes[0].legend(ncol=4, fontsize=7)
            axes[1].plot(t, err, "k")
            axes[1].set_ylabel("V - V_cmd (ft/s)")
            axes[1].set_xlabel("time since the learning request (s)")
            axes[1].set_title("Fig. 8: tracking error during learning")
            fig.savefig(out / "fig07_08_learning.png", dpi=110)
            plt.close(fig)

            Ks = [np.array(k) for k in rec["K_history"]]
            Ps = [np.array(p) for p in rec["P_history"]]
            fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), layout="constrained")
            axes[0].semilogy([np.linalg.norm(P - Ps[-1]) / np.linalg.norm(Ps[-1]) + 1e-17
                              for P in Ps], "o-")
            axes[0].set_title("Fig. 9: ||P_i - P_final|| / ||P_final||")
            axes[0].set_xlabel("iteration i")
            axes[1].semilogy([np.linalg.norm(K - K_lqr) / np.linalg.norm(K_lqr) for K in Ks],
                             "o-")
            axes[1].set_title("Fig. 10: ||K_i - K_lqr|| / ||K_lqr||")
            axes[1].set_xlabel("iteration i")
            for ax in axes:
                ax.grid(True, which="both")
            fig.savefig(out / "fig09_10_convergence.png", dpi=110)
            plt.close(fig)
            K1 = _gain(gcs) if rec["applied"] else K_factory
            gap1 = relative_cost_gap(system, K1, Q, R)
            err1 = np.linalg.norm(K1 - K_lqr) / np.linalg.norm(K_lqr)
            lines += ["## Algorithm 1 on the nonlinear plant, the paper's protocol (Figs. 7-10)",
                      "", "![learning](fig07_08_learning.png)", "",
                      "![convergence](fig09_10_convergence.png)", "",
                      "One episode flown on K0 ("
                      + ", ".join(f"{k} = {v:g}" for k, v in PAPER_PROTOCOL.items()) + "): "
                      f"applied = {rec['applied']}, {rec['iterations']} policy iterations, "
                      f"data rank {rec['rank']}/{rec['n_unknowns']}, condition number "
                      f"{_num(rec['condition_number'], '.2e')}, window {rec['window_s']} s of "
                      f"{rec['excitation_rms']:g} rad/s rms excitation in "
                      f"{rec['band_rad_s'][0]:g}-{rec['band_rad_s'][1]:g} rad/s, solve "
                      f"{_num(rec['solve_s'] and 1e3 * rec['solve_s'], '.2f')} ms. Learned gain: "
                      f"||K - K_lqr|| / ||K_lqr|| = {err1:.2e}, closed-loop cost gap on the "
                      f"linearization {gap1:.2e}.", ""]
            _set_params(gcs, old)

            # -- one more run, from the gain just learned (the defaults) ----------------
            _learn(gcs, svc.state_dir, obs)
            K2 = _gain(gcs)
            gap2 = relative_cost_gap(system, K2, Q, R)
            err2 = np.linalg.norm(K2 - K_lqr) / np.linalg.norm(K_lqr)

            # -- tracking: learned gain and the baseline (Figs. 11, 18) ----------------
            t_l, v_l, s_l = _step(gcs, obs, 68.0 + STEP_FT_S)
            _step(gcs, obs, 68.0)
            gcs.set_param("CTRL_BASELINE", 1)
            wait_for(lambda: obs.status.mode == AutopilotMode.BASELINE, 10, "BASELINE")
            t_b, v_b, s_b = _step(gcs, obs, 68.0 + STEP_FT_S)
            _step(gcs, obs, 68.0)
            gcs.set_param("CTRL_BASELINE", 0)
            settle_l, iae_l = _metrics(t_l, v_l, 68.0 + STEP_FT_S)
            settle_b, iae_b = _metrics(t_b, v_b, 68.0 + STEP_FT_S)
            fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True, layout="constrained")
            axes[0].plot(t_l, v_l, label="learned K (IRL)")
            axes[0].plot(t_b, v_b, "--", label="model-based LQR-PI baseline")
            axes[0].axhline(68.0 + STEP_FT_S, color="k", lw=0.6)
            axes[0].set_ylabel("V (ft/s)")
            axes[0].set_title("Figs. 11 and 18: +5 ft/s setpoint change (slewed at AS_SLEW), "
                              "learned vs baseline gain")
            axes[0].legend()
            axes[1].plot(t_l, np.degrees(s_l[:, 0]), label="delta_ao learned")
            axes[1].plot(t_l, np.degrees(s_l[:, 1]), label="delta_ec learned")
            axes[1].plot(t_b, np.degrees(s_b[:, 0]), "--", label="delta_ao baseline")
            axes[1].plot(t_b, np.degrees(s_b[:, 1]), "--", label="delta_ec baseline")
            axes[1].set_ylabel("deg")
            axes[1].set_xlabel("time since the step (s)")
            axes[1].legend(ncol=2, fontsize=8)
            fig.savefig(out / "fig11_18_tracking.png", dpi=110)
            plt.close(fig)
            lines += ["## Tracking with the learned gain and the baseline (Figs. 11, 18)", "",
                      "![tracking](fig11_18_tracking.png)", "",
                      "| gain | settles to 0.1 ft/s | integral of abs(e) (ft s) |",
                      "| --- | --- | --- |",
                      f"| learned (IRL) | {settle_l:.2f} s | {iae_l:.4f} |",
                      f"| baseline LQR-PI | {settle_b:.2f} s | {iae_b:.4f} |", ""]

            # -- repeated learning from the gain in use (history; Fig. 17) -------------
            solve_ms: list[float] = []

            def solve_time(_run) -> None:
                r = json.loads((svc.state_dir / "last_episode.json").read_text())
                if r.get("solve_s") is not None:
                    solve_ms.append(1e3 * r["solve_s"])

            runs = repeated_learning(gcs, obs, n_repeats, _gain(gcs), on_run=solve_time)
            gaps = [r.gap_after for r in runs]
            excitation_lines = paper_excitation(gcs, obs, svc.state_dir, system, Q, R)
            lines += ["## Repeated learning from the gain in use (Fig. 17)", "",
                      "![repeats](fig17_repeats.png)", "",
                      f"{n_repeats} learning runs in a row, each from the gain then in use "
                      f"(the default protocol): {summary(runs)}; solve time "
                      f"{_spread(solve_ms, '.2f', ' ms')} (the paper reports 38.5 ms in "
                      "MATLAB). The gap after each run:", "",
                      " ".join(f"{g:.1e}" for g in gaps), ""]

        # -- the envelope, model-free: 0 -> 20 deg in flight ------------------------------
        with flying_system(tmp, tmp / "state-envelope", INSTANCE,
                           plant_args=("--sync", "lockstep", "--eta-deg",
                                       f"{envelope_deg[0]:g}")) as (svc, obs, gcs):
            env = continuation(gcs, obs, list(envelope_deg), K_factory)
        ol_max, cl_max = _fig_envelope(out, plt, env, Q, R)
        lines += ["## The envelope learned in flight (extends Figs. 3-4)", "",
                  "![envelope](fig03_04_envelope_learned.png)", "",
                  f"The plant starts at the {envelope_deg[0]:g} deg trim with the factory gain; "
                  "the trim dihedral is then moved in flight one degree at a time "
                  "(`SIM_ETA_DEG` over MAVLink, forwarded to the plant as SimControl "
                  "SET_ETA), and at each the autopilot learns from the gain in use, once "
                  "steady, without the model of that dihedral. Judged against the Riccati "
                  f"gain of plant_sim's linearization there: {summary(env)}.", "",
                  "| eta (deg) | open-loop max Re (1/s) | learned closed-loop max Re (1/s) "
                  "| cost gap before | cost gap after | waited for steady (s) |",
                  "| --- | --- | --- | --- | --- | --- |",
                  *(f"| {r.eta_deg:g} | {o:+.4f} | {c:+.4f} | {r.gap_before:.2e} | "
                    f"{r.gap_after:.2e} | {r.waited_sim_s:.0f} |"
                    for r, o, c in zip(env, ol_max, cl_max, strict=True)), ""]

        a2_lines, a2 = algorithm2_sections(tmp, out, plt, INSTANCE, Q, R, n_repeats, _learn,
                                           _step, _metrics, _spread)
        lines += a2_lines
        _fig17(out, plt, solve_ms, gaps, a2["solve_ms"], a2["gaps"])
        err_lin, gap_lin, rec_lin = linear_plant_learning(tmp)
    from studies.noise_ladder import SCALES

    lines += noise_section(noise_seeds, noise_scales or SCALES, limits_seeds, limits_rms,
                           oe_seeds, oe_scales, oe_window_s)
    lines += ["## The same learning run on the linear plant", "",
              "plant_sim's linearization as the plant (`--model linear`), same services and "
              f"defaults, one run from the factory gain: {rec_lin['iterations']} iterations, "
              f"||K - K_lqr|| / ||K_lqr|| = {err_lin:.2e}, cost gap {gap_lin:.2e}.", ""]

    # -- Appendix B: the gains ---------------------------------------------------------
    def fmt(K):
        return "\n".join("| " + " | ".join(f"{v:.5g}" for v in row) + " |" for row in K)

    head = ("| V' | alpha' | h' | theta' | q' | eta' | eta_dot' | e |\n"
            "| --- | --- | --- | --- | --- | --- | --- | --- |")
    lines += ["## Learned gains against the LQR-PI (the paper's Appendix B)", "",
              "K_lqr (scipy's Riccati solution on plant_sim's linearization):", "", head,
              fmt(K_lqr), "", "K learned, one episode from K0 (Algorithm 1, the paper's "
              "protocol):", "", head, fmt(K1), "",
              "K learned by the next run, from that gain:", "", head, fmt(K2), "",
              "| gain | relative error to K_lqr | closed-loop cost gap |", "| --- | --- | --- |",
              f"| one episode from K0 | {err1:.2e} | {gap1:.2e} |",
              f"| next run | {err2:.2e} | {gap2:.2e} |", ""]
    head2 = "| " + " | ".join(Z_BAR_NAMES) + " |\n|" + " --- |" * len(Z_BAR_NAMES)
    lines += ["Algorithm 2 (K_bar on z_bar; the paper lists only the final values): K_lqr "
              "M_bar, the learned K_bar, and after one more run:", "", head2,
              fmt(a2["target"]), "", head2, fmt(a2["K1"]), "", head2, fmt(a2["K2"]), "",
              "| Algorithm 2 gain | relative error to K_lqr M_bar | closed-loop cost gap |",
              "| --- | --- | --- |",
              f"| one episode | {a2['err1']:.2e} | {a2['gap1']:.2e} |",
              f"| + one more run | {a2['err2']:.2e} | {a2['gap2']:.2e} |", ""]
    lines += ["## Where the paper's settings fail, and what the project does instead", "",
              "- **K0 = 0** (Remark 11): refused by the checks (section above); the paper's "
              "protocol starts Algorithm 1 from integral action plus climb-rate damping and "
              "Algorithm 2 from K_lqr(Q, 100 R) M_bar; the default starts from the gain in use.",
              "- **The altitude left out** of the design model: repeated learning drifts "
              "(docs/learning/algorithm1.md); Algorithm 1 keeps it, Algorithm 2 (whose "
              "filters cannot) averages its effect over a long window.",
              "- **The Algorithm 2 transient**: the paper collects data from t = 0 with cold "
              "filters; the parameterization error decays only like (5t)^5 exp(-5t) (Fig. 16, "
              "the estimate started cold). The autopilot runs the filters on the rates, at "
              "rest from engagement, so no data are lost to it. Its model-free options "
              "(IRL_A2_COST = 0, IRL_A2_K0 = 0) fail on the nonlinear plant (P_0 indefinite, "
              "or data from the slow integral-only loop that fail in 5 of 5 seeds, measured "
              "as given at IRL_A2_COST in autopilot/parameters.py), so the defaults use the "
              "packaged model.",
              *excitation_lines, ""]
    (out / "README.md").write_text("\n".join(lines))
    return out / "README.md"

