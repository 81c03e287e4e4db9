"""The paper's integral reinforcement learning as a learning method (Algorithms 1 and 2).

One episode flies the behaviour gain with a sum-of-sines excitation on v and integrates the
data of eq. (26) over intervals of ``IRL_DT`` (``autopilot.episode.Episode``); the solve is
model-free policy iteration (Kleinman, seed paper Lemma 1) with the confidence check of
``learning.confidence``. Algorithm 1 learns on z = [x_c'; e] with Q = diag(LQR_Q_*);
Algorithm 2 on the filter states z_bar of eq. (33), with the paper's Q_bar = M_bar^T Q M_bar
(``IRL_A2_COST`` 1, needs the design model) or the model-free cost on the measured error and
the control rate (0).
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.boundary import Burst, Measurement
from autopilot.episode import Episode, EpisodeSettings
from autopilot.learning.algorithm2 import measured_cost, model_cost
from autopilot.learning.confidence import solve_with_confidence
from autopilot.methods.base import SolveJob
from autopilot.settings import A2_ORDER, N_CTRL, ControlSettings
from autopilot.z_sources import LastStep, StepZ, ZSources

MIN_ROWS_PER_UNKNOWN = 1.8
"""Least-squares rows per unknown a window must give (228 unknowns -> 411 intervals)."""


class IrlMethod:
    """``IRL_METHOD`` 0: Algorithm 1 or 2 by ``IRL_ALGO``."""

    name = "IRL"

    def refusal(self, s: ControlSettings) -> str | None:
        return None

    def begin(self, s: ControlSettings, h: float, seed: int, t_s: float) -> tuple[Episode, str]:
        k = max(1, round(s.interval_s / h))
        n = max(1, round(s.window_s / (k * h)))
        n_z = s.n_z()
        unknowns = n_z * (n_z + 1) // 2 + N_CTRL * n_z
        n_min = math.ceil(MIN_ROWS_PER_UNKNOWN * unknowns)
        note = ""
        if n < n_min:  # e.g. Algorithm 2's 228 unknowns: a longer window, said in the text
            note = f"; window extended to {n_min * k * h:.1f} s for {unknowns} unknowns"
            n = n_min
        ep = Episode(EpisodeSettings(s.algorithm, n_z, N_CTRL, h, k, n, s.excitation_rms,
                                     s.band_rad_s, s.n_sines, seed), t_s)
        return ep, f"Algorithm {s.algorithm}, {{stage}}, {ep.settings.window_s:.1f} s{note}"

    def record(self, ep: Episode, m: Measurement, burst: Burst | None, zs: StepZ,
               last: LastStep | None) -> None:
        # a panel needs the step before it, flown with the excitation (a lost step or the
        # excitation's first step starts no panel)
        if last is not None and m.step == last.step + 1 and last.exploring:
            ep.add_step(m.step, zs.Z, zs.V, zs.h_sub)

    def exploration(self, ep: Episode, m: Measurement) -> np.ndarray:
        return ep.exploration(m.t_s)

    def job(self, ep: Episode, s: ControlSettings, K_in_use: np.ndarray,
            z_sources: ZSources) -> SolveJob:
        if s.algorithm == 1:
            Q = np.diag(s.q_diag)
        elif s.a2_model_cost and s.m_bar is not None:
            Q = model_cost(np.diag(s.a2_q_diag()), s.m_bar)  # the paper's M_bar^T Q M_bar
        else:  # model-free cost on the measured error and the control rate
            Q = measured_cost(A2_ORDER, N_CTRL, 1, error_weight=s.q_diag[-1])
        data = ep.data()
        if s.center_data or z_sources.state_filters_running:
            data = data.centered()
        return SolveJob(solve_with_confidence, data, Q, np.diag(s.r_diag), K_in_use,
                        {"max_disagreement": s.max_disagreement})
