"""Output error on antithetic windows as a learning method (``IRL_METHOD`` 1).

The noisy-sensor alternative to the paper's IRL (``learning.antithetic``): the episode flies
+w, a quiet gap, then -w (``autopilot.episode.AntitheticEpisode``), keeping every sub-sample's
raw readings and the actuators' ramps; the solve fits the packaged model's parameters to them
(output error), and applies the LQR-PI gain of the fit only when draws from its covariance put
the expected cost gap within ``OE_MAX_GAP``. Full state only (Algorithm 1's gain).
"""

from __future__ import annotations

import numpy as np

from autopilot.boundary import Burst, Measurement
from autopilot.episode import AntitheticEpisode, AntitheticSettings
from autopilot.learning.antithetic import (
    AntitheticPlan,
    measured_derivative_rows,
    solve_antithetic,
    sub_sample_rows,
)
from autopilot.methods.base import SolveJob
from autopilot.settings import N_CTRL, N_STATES, ControlSettings
from autopilot.z_sources import U_P, LastStep, StepZ, ZSources


class OutputErrorMethod:
    """``IRL_METHOD`` 1."""

    name = "output error"

    def refusal(self, s: ControlSettings) -> str | None:
        if s.algorithm != 1:
            return "output error (IRL_METHOD 1) learns on full state: set IRL_ALGO 1"
        if s.oe_model is None:
            return "output error needs the design model to start its fit"
        if not s.oe_w_min_rad_s < s.band_rad_s[1]:
            return (f"output error's band is empty: OE_W_MIN {s.oe_w_min_rad_s:g} rad/s is "
                    f"not below EXC_W_MAX {s.band_rad_s[1]:g}")
        return None

    def begin(self, s: ControlSettings, h: float, seed: int,
              t_s: float) -> tuple[AntitheticEpisode, str]:
        plan = AntitheticPlan(max(1, round(s.oe_window_s / h)), max(0, round(s.oe_gap_s / h)))
        A, B, C = s.oe_model
        ep = AntitheticEpisode(AntitheticSettings(
            N_CTRL, h, plan, s.oe_excitation_rms, (s.oe_w_min_rad_s, s.band_rad_s[1]),
            s.n_sines, seed,
            np.asarray(A, float), np.asarray(B, float), np.asarray(C, float), s.oe_max_gap))
        w, gap = plan.window_steps * h, plan.gap_steps * h
        return ep, f"output error, {{stage}}: +w {w:.0f} s, quiet {gap:.0f} s, -w {w:.0f} s"

    def record(self, ep: AntitheticEpisode, m: Measurement, burst: Burst | None, zs: StepZ,
               last: LastStep | None) -> None:
        """The readings of the period just ended: every sub-sample the burst has (the Sensors
        sample alone without one), the actuators ramped linearly from the last period's end
        (the plant ramps each command over its period)."""
        has_burst = burst is not None and burst.matches(m)
        if ep.step0 is None:
            if has_burst:  # the sub-samples flow: excite from this period's command on
                ep.begin(m.step)
            return
        if last is None or m.step != last.step + 1:
            return  # a lost period stays missing (the solve rejects a run with gaps)
        u_now = m.u[U_P]
        rows_d = measured_derivative_rows(m.missing_derivatives)
        if has_burst:
            n, h_sub = len(burst.airspeed_ft_s), burst.h_sub_s
            y = sub_sample_rows(m.x, burst.x_dot, burst.airspeed_ft_s, m.missing_derivatives,
                                rows_d)
        else:  # no burst: one reading per period, flagged in the readings as not taken
            n = ep.recorder.n_sub if ep.recorder is not None else 1
            h_sub = ep.h_sub_s if ep.recorder is not None else ep.settings.control_step_s
            y = np.full((n, N_STATES + len(rows_d)), np.nan)
            y[-1, :N_STATES] = m.x
            y[-1, N_STATES:] = m.x_dot[list(rows_d)]
        frac = np.arange(1, n + 1) / n
        u = last.u_p + np.outer(frac, u_now - last.u_p)
        ep.add_period(m.step, y, u, h_sub, rows_d)

    def exploration(self, ep: AntitheticEpisode, m: Measurement) -> np.ndarray:
        return ep.exploration_at(m.step)

    def job(self, ep: AntitheticEpisode, s: ControlSettings, K_in_use: np.ndarray,
            z_sources: ZSources) -> SolveJob:
        return SolveJob(solve_antithetic, ep.data(), np.diag(s.q_diag), np.diag(s.r_diag),
                        K_in_use)
