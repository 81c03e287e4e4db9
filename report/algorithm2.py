"""The Algorithm 2 part of ``make report`` (the paper's Figs. 12-16, Algorithm 2 in 17-18).

One run of the real services with OUTPUT-ONLY sensors (the plant publishes V, V' and the
actuators; ``--algorithm 2`` in the autopilot), driven over MAVLink: one learning episode
from the model-based K_bar0 (Figs. 12-15), one more run from the learned gain, a +5 ft/s
step with the learned K_bar and with the model-based K M_bar (Fig. 18), the estimated
airspeed of the state parameterization against the actual one (Fig. 16, computed from the recorded
actuators and V with the autopilot's filter realization), and repeated episodes with new
excitation seeds (Fig. 17). Every number is computed here.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from autopilot.baseline import load_design_model, m_bar
from autopilot.learning.algorithm2 import (
    ParameterizationFilters,
    output_feedback_cost,
    parameterization_matrices,
)
from autopilot.learning.augmented import augment, lqr_pi
from autopilot.settings import FILTER_REALIZATION
from hfa_bus import AutopilotMode
from hfa_bus.units import M_TO_FT
from hfa_harness.system import Gcs, Observer, flying_system, wait_for

OBSERVER_POLE = -5.0


class Judge:
    """Cost gap and gain error of a 2 x 19 K_bar on the paper's 6-state design model (its
    filters have no altitude), with Algorithm 2's weights (Q without the h' entry)."""

    def __init__(self, Q, R):
        self.dm = load_design_model()
        d = self.dm.design
        Q = np.asarray(Q, float)
        if Q.shape[0] != d.n + 1:  # the 8-entry weights of Algorithm 1: drop h'
            Q = np.delete(np.delete(Q, 2, axis=0), 2, axis=1)
        self.Q, self.R = Q, R
        self.M = m_bar(self.dm, OBSERVER_POLE)
        filters = ParameterizationFilters(d.n, 2, 1, OBSERVER_POLE, FILTER_REALIZATION)
        self.Af, self.b = filters.Af, filters.b
        self.K_lqr, self.P = lqr_pi(augment(d.A, d.B, d.C), Q, R)
        self.target = self.K_lqr @ self.M
        self.J_star = float(np.trace(self.M.T @ self.P @ self.M))

    def gap(self, K_bar) -> float:
        d = self.dm.design
        J = output_feedback_cost(d.A, d.B, d.C, self.Af, self.b, np.asarray(K_bar), self.Q,
                                 self.R, self.M)
        return (J - self.J_star) / self.J_star

    def error(self, K_bar) -> float:
        return float(np.linalg.norm(np.asarray(K_bar) - self.target)
                     / np.linalg.norm(self.target))


def _stored_gain(state_dir: Path) -> np.ndarray:
    return np.array(json.loads((state_dir / "learned_gain.json").read_text())["K"])


def estimated_airspeed(t, v_ft_s, u_p, start: int) -> np.ndarray:
    """V estimated by the state parameterization (Lemma 2, eq. (32)) from the recorded
    actuators ``u_p`` (n, 2) and airspeed: filters at rest at sample ``start`` on deviations
    from the values there, ``V_hat = V(start) + (M_u zeta_u + M_y zeta_y)[0]``. NaN before
    ``start``."""
    d = load_design_model().design
    filters = ParameterizationFilters(d.n, 2, 1, OBSERVER_POLE, FILTER_REALIZATION)
    par = parameterization_matrices(d.A, d.B, d.C, filters.Af, filters.b)
    u0, v0 = u_p[start].copy(), float(v_ft_s[start])
    filters.reset(np.zeros(2), [0.0])
    out = np.full(len(t), np.nan)
    out[start] = v0
    for k in range(start + 1, len(t)):
        filters.step(u_p[k] - u0, [v_ft_s[k] - v0], t[k] - t[k - 1])
        out[k] = v0 + par.estimate_state(filters.zeta_u, filters.zeta_y)[0]
    return out


def _rows(obs: Observer, t0: float, t1: float):
    rows = [r for r in list(obs.rows) if t0 <= r.time_ns * 1e-9 <= t1]
    t = np.array([r.time_ns * 1e-9 for r in rows])
    v = np.array([r.airspeed_m_s for r in rows]) * M_TO_FT
    u_p = np.array([[r.delta_ao_rad, r.delta_ec_rad] for r in rows])
    zd = np.array([[r.d_airspeed_m_s2 * M_TO_FT, r.d_alpha_rad_s, r.d_theta_rad_s,
                    r.d_q_rad_s2, r.d_eta_rad_s, r.d_eta_dot_rad_s2] for r in rows])
    # (the design model's x_p: Algorithm 2's filters leave the altitude out)
    return t, v, u_p, zd


def algorithm2_sections(tmp: Path, out: Path, plt, instance: int, Q, R, n_repeats: int,
                        learn, step, metrics, spread) -> tuple[list[str], dict]:
    """Run the Algorithm 2 scenario; write its figures into ``out``; return the report's
    Markdown lines and the figures for the appendix and the summary table."""
    judge = Judge(Q, R)
    lines: list[str] = []
    with flying_system(tmp, tmp / "state-a2", instance,
                       plant_args=("--sync", "lockstep", "--measurement", "output"),
                       autopilot_args=("--algorithm", "2")) as (svc, obs, gcs):
        gcs: Gcs
        t_learn = obs.sim_time()
        rec = learn(gcs, svc.state_dir, obs)  # one episode: the paper's Algorithm 2
        obs.wait_sim_time(obs.sim_time() + 5.0, 60)
        t, v, u_p, zd = _rows(obs, t_learn - 1.0, obs.sim_time())
        t = t - t_learn
        K1 = _stored_gain(svc.state_dir)
        window = rec["window_s"]

        fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True, layout="constrained")
        names = ["V' (ft/s^2)", "alpha' (rad/s)", "theta' (rad/s)", "q' (rad/s^2)",
                 "eta' (rad/s)", "eta_dot' (rad/s^2)"]
        for i, n in enumerate(names):
            axes[0].plot(t, zd[:, i] / max(np.max(np.abs(zd[:, i])), 1e-30), label=n, lw=0.6)
        axes[0].axvline(window, color="k", lw=0.8, ls=":")
        axes[0].set_ylabel("x_p' (each / its max)")
        axes[0].set_title("Fig. 12: state derivative during Algorithm 2 learning (ground "
                          "truth; the autopilot sees only V, V' and the actuators)")
        axes[0].legend(ncol=3, fontsize=7)
        axes[1].plot(t, v - 68.0, "k", lw=0.8)
        axes[1].axvline(window, color="k", lw=0.8, ls=":")
        axes[1].set_ylabel("V - V_cmd (ft/s)")
        axes[1].set_xlabel("time since the learning request (s); dotted: end of the window")
        axes[1].set_title("Fig. 13: tracking error during and after learning (Algorithm 2)")
        fig.savefig(out / "fig12_13_algorithm2_learning.png", dpi=110)
        plt.close(fig)

        Ks = [np.array(k) for k in rec["K_history"]]
        Ps = [np.array(p) for p in rec["P_history"]]
        P_target = judge.M.T @ judge.P @ judge.M
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), layout="constrained")
        axes[0].semilogy([np.linalg.norm(P - P_target) / np.linalg.norm(P_target)
                          for P in Ps], "o-")
        axes[0].set_title("Fig. 14: ||P_bar_i - M_bar' P* M_bar|| / ||M_bar' P* M_bar||")
        axes[0].set_xlabel("iteration i")
        axes[1].semilogy([judge.error(K) for K in Ks], "o-")
        axes[1].set_title("Fig. 15: ||K_bar_i - K_lqr M_bar|| / ||K_lqr M_bar||")
        axes[1].set_xlabel("iteration i")
        for ax in axes:
            ax.grid(True, which="both")
        fig.savefig(out / "fig14_15_algorithm2_convergence.png", dpi=110)
        plt.close(fig)

        learn(gcs, svc.state_dir, obs)  # one more run, from the learned K_bar
        K2 = _stored_gain(svc.state_dir)

        # -- tracking with the learned K_bar and the baseline K M_bar; Fig. 16 ----------
        t_before = obs.sim_time()
        obs.wait_sim_time(t_before + 2.0, 60)
        t_l, v_l, s_l = step(gcs, obs, 68.0 + 5.0)
        step(gcs, obs, 68.0)
        gcs.set_param("CTRL_BASELINE", 1)
        wait_for(lambda: obs.status.mode == AutopilotMode.BASELINE, 10, "BASELINE")
        t_b, v_b, s_b = step(gcs, obs, 68.0 + 5.0)
        step(gcs, obs, 68.0)
        gcs.set_param("CTRL_BASELINE", 0)
        settle_l, iae_l = metrics(t_l, v_l, 73.0)
        settle_b, iae_b = metrics(t_b, v_b, 73.0)

        # the step with the learned gain, with 2 s of trim before it, for the estimate
        tt, vv, uu, _ = _rows(obs, t_before, t_before + 2.0 + 30.0)
        tt = tt - tt[0] - 2.0
        at_rest = estimated_airspeed(tt, vv, uu, 0)
        cold = estimated_airspeed(tt, vv, uu, int(np.searchsorted(tt, 1.0)))
        settled = tt > 1.0 + 7.5
        cold_err = np.abs(cold - vv)
        fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True, layout="constrained")
        axes[0].plot(tt, vv, "k", label="actual V")
        axes[0].plot(tt, at_rest, "--", label="estimated V (filters at rest at trim)")
        axes[0].plot(tt, cold, ":", label="estimated V (filters started 1 s into the step)")
        axes[0].axhline(73.0, color="gray", lw=0.6)
        axes[0].set_ylabel("V (ft/s)")
        axes[0].set_title("Fig. 16: actual and parameterization-estimated airspeed, +5 ft/s "
                          "step with the learned K_bar")
        axes[0].legend(fontsize=8)
        axes[1].semilogy(tt, np.abs(at_rest - vv) + 1e-12, "--", label="at rest")
        axes[1].semilogy(tt, cold_err + 1e-12, ":", label="started 1 s into the step")
        axes[1].set_ylabel("|V_hat - V| (ft/s)")
        axes[1].set_xlabel("time since the step (s)")
        axes[1].legend(fontsize=8)
        fig.savefig(out / "fig16_algorithm2_estimate.png", dpi=110)
        plt.close(fig)

        fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True, layout="constrained")
        axes[0].plot(t_l, v_l, label="learned K_bar (IRL, Algorithm 2)")
        axes[0].plot(t_b, v_b, "--", label="model-based K_lqr M_bar")
        axes[0].axhline(73.0, color="k", lw=0.6)
        axes[0].set_ylabel("V (ft/s)")
        axes[0].set_title("Fig. 18 (Algorithm 2): +5 ft/s step, learned vs baseline")
        axes[0].legend()
        for j, name in enumerate(("delta_ao", "delta_ec")):
            axes[1].plot(t_l, np.degrees(s_l[:, j]), label=f"{name} learned")
            axes[1].plot(t_b, np.degrees(s_b[:, j]), "--", label=f"{name} baseline")
        axes[1].set_ylabel("deg")
        axes[1].set_xlabel("time since the step (s)")
        axes[1].legend(ncol=2, fontsize=8)
        fig.savefig(out / "fig18_algorithm2_tracking.png", dpi=110)
        plt.close(fig)

        # -- Fig. 17 for Algorithm 2: repeated episodes with new seeds -------------------
        solve_ms, gaps, outcomes = [], [], {}
        for _ in range(n_repeats):
            before = (svc.state_dir / "last_episode.json").stat().st_mtime_ns
            r = learn(gcs, svc.state_dir, obs)
            fresh = (svc.state_dir / "last_episode.json").stat().st_mtime_ns != before
            key = ("refused to start" if not fresh else
                   "applied" if r["applied"] else f"rejected: {r['reason_code']}")
            outcomes[key] = outcomes.get(key, 0) + 1
            if fresh and r["solve_s"] is not None:
                solve_ms.append(1e3 * r["solve_s"])
            gaps.append(judge.gap(_stored_gain(svc.state_dir)))

    gap1, gap2 = judge.gap(K1), judge.gap(K2)
    err1, err2 = judge.error(K1), judge.error(K2)
    lines += ["## Algorithm 2 on the nonlinear plant, output feedback (Figs. 12-16)", "",
              "The plant publishes only V, V' and the actuator signals (`--measurement "
              "output`); the autopilot learns the 2 x 19 K_bar on z_bar = [zeta_u'; zeta_y'; "
              "e] (eq. (33)) with the paper's cost Q_bar = M_bar' Q M_bar and K_bar0 = "
              "K_lqr(Q, 100 R) M_bar (both from the packaged design model, parameters "
              "IRL_A2_COST and IRL_A2_K0: the model-free options fail on this plant, see "
              "below).", "",
              "![learning](fig12_13_algorithm2_learning.png)", "",
              "![convergence](fig14_15_algorithm2_convergence.png)", "",
              f"One episode: {rec['iterations']} policy iterations, data rank {rec['rank']}/"
              f"{rec['n_unknowns']}, condition number {rec['condition_number']:.2e}, window "
              f"{window} s of {rec['excitation_rms']:g} rad/s rms excitation in "
              f"{rec['band_rad_s'][0]:g}-{rec['band_rad_s'][1]:g} rad/s, solve "
              f"{1e3 * rec['solve_s']:.1f} ms. Learned K_bar: ||K_bar - K_lqr M_bar|| / "
              f"||K_lqr M_bar|| = {err1:.2e}, closed-loop cost gap {gap1:.2e} (after one more "
              f"run: {err2:.2e}, {gap2:.2e}).", "",
              "![estimate](fig16_algorithm2_estimate.png)", "",
              f"The estimate from filters at rest at the trim follows V to "
              f"{np.nanmax(np.abs(at_rest - vv)):.2e} ft/s through the step (the model is "
              "the 68 ft/s linearization); started cold 1 s into the step it needs the "
              f"parameterization transient to decay (error {cold_err[np.searchsorted(tt, 2.0)]:.2f}"
              f" ft/s 1 s after its start, {np.nanmax(cold_err[settled]):.2e} ft/s from 7.5 s "
              "after it). That transient is why the paper's protocol, which learns from t = 0 "
              "with cold filters, fails (docs/theory/irl.md section 3); the autopilot's "
              "filters run on "
              "the rates and start at rest.", "",
              "![tracking](fig18_algorithm2_tracking.png)", "",
              "| gain (Algorithm 2) | settles to 0.1 ft/s | integral of abs(e) (ft s) |",
              "| --- | --- | --- |",
              f"| learned K_bar (IRL) | {settle_l:.2f} s | {iae_l:.4f} |",
              f"| baseline K_lqr M_bar | {settle_b:.2f} s | {iae_b:.4f} |", "",
              f"Repeated Algorithm 2 episodes ({n_repeats}, each from the gain then in use, new "
              "excitation seed): outcomes "
              + ", ".join(f"{k} x{v}" for k, v in sorted(outcomes.items()))
              + f"; solve time {spread(solve_ms, '.1f', ' ms')} (the paper: 56.9 ms in "
              f"MATLAB); cost gap of the gain in use after each {spread(gaps, '.2e', '')}.",
              ""]
    summary = {"K1": K1, "K2": K2, "target": judge.target, "err1": err1, "err2": err2,
               "gap1": gap1, "gap2": gap2, "solve_ms": solve_ms, "gaps": gaps,
               "t_l": t_l, "v_l": v_l}
    return lines, summary
