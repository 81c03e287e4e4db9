"""The information limit of a noisy learning window (issue 15): the Cramer-Rao bound.

What can ANY unbiased estimator learn from one window of noisy data, whatever its
treatment of the data? For the linear plant at 5 deg (the packaged design model), with the
inputs known (the autopilot knows what it commands) and the sensors white and Gaussian (the
``typical`` set of ``plant_sim.sensors``, scaled, one sample per physics step), the data are

    y_k = x(t_k; theta) + b + n_k,    x' = A x + B u + d,    n_k ~ N(0, diag(std^2))

with ``theta`` the entries of the dynamic rows of ``[A B]`` (V', alpha', q', eta_dot': 36;
the kinematic rows h' = V0 (theta - alpha), theta' = q, eta' = eta_dot are known), and as
nuisance parameters the initial state (7), a constant disturbance on the dynamic rows ``d``
(the trim is not known exactly: 4) and the sensors' offsets ``b`` (7). The measured
derivatives (accelerometer V', vertical speed h') read ``x' = A x + B u + d`` itself; the
pitch and panel gyros are the q and eta_dot readings again (no new information). The
Fisher information is ``F = sum_k J_k^T W J_k`` (``J_k = dy_k / d(parameters)``, from the
sensitivity equations ``S' = A S + dA/dtheta x + dB/dtheta u``, integrated with the plant's
zero-order hold), and ``cov(theta_hat) >= (F^-1)_theta`` (the Schur complement: the nuisance
parameters are estimated too).

The inputs are those of the closed loop in rate form, ``u' = -K (x', e) + w``, flying the
autopilot's start gain with its excitation ``w`` (the multisine of ``autopilot.learning.
excitation``, the autopilot's band and number of sines, the given rms), noise-free: the sensor
noise fed back adds a little excitation, so leaving it out makes the bound a little
pessimistic. The cost gap of a model estimate is that of its LQR-PI gain
(``autopilot.baseline.cost_gap``); drawn from ``N(theta, CRB)`` (seeded), its median and
90th percentile say what an efficient estimator would reach: the issue's bar "every applied
gain within 1e-3, at most one rejection in 10" needs the 90th percentile under it.

``--antithetic``: the bound for the odd part of two windows flown with mirrored excitations
(``autopilot.learning.output_error``): the trim and the offsets cancel there and the noise
variance halves. ``python -m studies.noise_crb --scale 0.01 0.1 --rms 1e-3 2e-3 --window 120
600`` (about 10 s per 120 s of window).
"""

from __future__ import annotations

import argparse
import math
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402

from autopilot.baseline import cost_gap, load_design_model, with_model  # noqa: E402
from autopilot.gains import start_gain  # noqa: E402
from autopilot.learning.antithetic import DYNAMIC_ROWS, draw_models  # noqa: E402
from autopilot.learning.augmented import augment, lqr_pi  # noqa: E402
from autopilot.learning.excitation import sum_of_sines  # noqa: E402
from autopilot.parameters import ParameterStore  # noqa: E402
from autopilot.settings import control_settings  # noqa: E402
from plant_sim.boundary import STATE_TO_SI  # noqa: E402
from plant_sim.sensors import CHANNEL_NAMES, N_STATES, TYPICAL, SensorSet  # noqa: E402
from plant_sim.simulate import DEFAULT_PHYSICS_STEP_S  # noqa: E402


def measured_channels(sensors: SensorSet) -> tuple[list[int], np.ndarray]:
    """The independent readings of ``sensors``: slots (states 0-6, then derivatives whose
    own sensor gives them) and their std in the MODEL's units (ft, rad)."""
    slots = list(range(N_STATES)) + sorted(
        7 + i for i, src in sensors.derivative_source.items() if src == 7 + i)
    std = np.array([sensors.channels[CHANNEL_NAMES[s]].std if CHANNEL_NAMES[s] in
                    sensors.channels else 0.0 for s in slots])
    return slots, std / STATE_TO_SI[[s % 7 for s in slots]]


def closed_loop_inputs(A, B, C, K, w: np.ndarray, h: float) -> np.ndarray:
    """``[x, u]`` (deviations) at each step of the rate-form closed loop ``u' = -Kx x' -
    Ke e + w`` (``e = C x``), ``w`` held over each step: shape ``(len(w), n + m)``."""
    n, m = B.shape
    Kx, Ke = K[:, :n], K[:, n:]
    F = np.zeros((n + m, n + m))
    F[:n, :n], F[:n, n:] = A, B
    F[n:, :n] = -Kx @ A - Ke @ C
    F[n:, n:] = -Kx @ B
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n + m, :n + m] = F
    big[n:n + m, n + m:] = np.eye(m)
    E = sla.expm(big * h)
    Fd, Gd = E[:n + m, :n + m], E[:n + m, n + m:]
    s = np.zeros(n + m)
    out = np.empty((len(w), n + m))
    for k, wk in enumerate(w):
        out[k] = s
        s = Fd @ s + Gd @ wk
    return out


def fisher_information(A, xu: np.ndarray, h: float, slots, std, rows=DYNAMIC_ROWS,
                       chunk: int = 2000) -> np.ndarray:
    """``F`` for the parameters ``(theta, x0, d, b)`` (module docstring), ``theta`` ordered
    row by row over ``rows``, each row's columns ``[A | B]``. ``xu``: ``[x, u]`` per sample."""
    n = A.shape[0]
    cols = xu.shape[1]
    p = len(rows) * cols
    nd = len(rows)
    n_par = p + n + nd + n
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n], big[:n, n:] = A, np.eye(n)
    E = sla.expm(big * h)
    Ad, Gam = E[:n, :n], E[:n, n:]
    Ed = np.zeros((n, nd))
    Ed[list(rows), range(nd)] = 1.0
    W = np.where(std > 0, 1.0 / np.maximum(std, 1e-300) ** 2, 0.0)
    state = [s for s in slots if s < 7]
    deriv = [s - 7 for s in slots if s >= 7]
    Sx = np.zeros((n, n_par))  # d x / d parameters
    Sx[:, p:p + n] = np.eye(n)
    F = np.zeros((n_par, n_par))
    rows_idx = np.repeat(np.array(rows), cols)  # parameter j sits in row rows_idx[j]
    col_idx = np.tile(np.arange(cols), nd)
    Js = []
    for k in range(len(xu)):
        forcing = np.zeros((n, n_par))  # d x' / d parameters beyond A S
        forcing[rows_idx, np.arange(p)] = xu[k, col_idx]
        forcing[:, p + n:p + n + nd] = Ed
        xdot = A @ Sx + forcing
        J = np.vstack([Sx[state], xdot[deriv]])
        J[np.arange(len(state)), p + n + nd + np.array(state)] = 1.0  # offsets b
        Js.append(J)
        if len(Js) == chunk or k == len(xu) - 1:
            Jc = np.concatenate(Js)
            Wc = np.tile(W, len(Js))
            F += (Jc.T * Wc) @ Jc
            Js = []
        Sx = Ad @ Sx + Gam @ forcing
    return F


def theta_covariance(F: np.ndarray, p: int) -> np.ndarray:
    """The bound on ``theta``'s covariance: ``(F^-1)[:p, :p]`` (nuisance estimated too)."""
    cov = np.linalg.inv(F)[:p, :p]
    return 0.5 * (cov + cov.T)


def gap_draws(A, B, C, L: np.ndarray, Q, R, gap_of, rows=DYNAMIC_ROWS, draws: int = 40,
              seed: int = 1) -> np.ndarray:
    """``gap_of(K)`` for the LQR-PI gains ``K`` of models ``[A B]`` moved on ``rows`` by
    ``L z`` (``z`` standard normal, seeded; ``L L^T`` the covariance), sorted; ``inf`` where
    a draw has no gain."""
    out = []
    for A_d, B_d in draw_models(A, B, L, rows, draws, seed):
        try:
            K, _ = lqr_pi(augment(A_d, B_d, C), Q, R)
            out.append(float(gap_of(K)))
        except (ValueError, np.linalg.LinAlgError):
            out.append(math.inf)
    return np.sort(np.array(out))


def bound(scale: float, rms: float, window_s: float, seed: int = 0, draws: int = 40,
          antithetic: bool = False) -> dict:
    """One cell: the cost gaps an efficient estimator would reach, and the excursions.
    ``antithetic``: from the odd part of two mirrored windows of ``window_s`` each (the
    trim and the offsets cancel: not estimated; the noise variance halves)."""
    model = load_design_model()
    values = ParameterStore().values()
    settings = with_model(control_settings(values), model)
    c = model.control
    K = start_gain(settings)[0]
    h = DEFAULT_PHYSICS_STEP_S
    t = np.arange(int(round(window_s / h))) * h
    m = c.B.shape[1]
    w = sum_of_sines(m, n_sines=settings.n_sines, band_rad_s=settings.band_rad_s, rms=rms,
                     seed=seed)(t)
    xu = closed_loop_inputs(c.A, c.B, c.C, K, w.reshape(len(t), m), h)
    slots, std = measured_channels(TYPICAL.scaled(scale))
    F = fisher_information(c.A, xu, h, slots, std)
    if antithetic:
        n_keep = len(DYNAMIC_ROWS) * xu.shape[1] + c.A.shape[0]  # theta and x0
        F = 2.0 * F[:n_keep, :n_keep]
    p = len(DYNAMIC_ROWS) * xu.shape[1]
    cov = theta_covariance(F, p)
    gaps = gap_draws(c.A, c.B, c.C, np.linalg.cholesky(cov + 1e-30 * np.eye(p)),
                     np.diag(settings.q_diag), np.diag(settings.r_diag),
                     lambda K: cost_gap(model, K, settings), draws=draws, seed=seed + 1)
    return dict(median=float(np.median(gaps)), p90=float(gaps[int(0.9 * len(gaps))]),
                dv_m_s=float(np.max(np.abs(xu[:, 0])) * STATE_TO_SI[0]),
                deta_deg=float(np.degrees(np.max(np.abs(xu[:, 5])))))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.noise_crb", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scale", type=float, nargs="+", default=[0.01, 0.1])
    ap.add_argument("--rms", type=float, nargs="+", default=[1e-3, 2e-3])
    ap.add_argument("--window", type=float, nargs="+", default=[120.0])
    ap.add_argument("--draws", type=int, default=40)
    ap.add_argument("--antithetic", action="store_true",
                    help="the odd part of two mirrored windows of --window each")
    a = ap.parse_args(argv)
    if not all(s > 0 and math.isfinite(s) for s in a.scale):
        ap.error("--scale: each must be a positive number (the typical set's factor)")
    if not all(0 < r <= 0.1 for r in a.rms):
        ap.error("--rms: each must be in (0, 0.1] rad/s")
    if not all(1.0 <= w <= 3600.0 for w in a.window):
        ap.error("--window: each must be in [1, 3600] s")
    if not 10 <= a.draws <= 1000:
        ap.error("--draws must be in [10, 1000]")
    print("| sensors | excitation rms (rad/s) | window (s) | cost gap, median | 90th pct "
          "| excursion V (m/s), dihedral (deg) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for scale in a.scale:
        for rms in a.rms:
            for window in a.window:
                r = bound(scale, rms, window, draws=a.draws, antithetic=a.antithetic)
                print(f"| typical x {scale:g} | {rms:g} | {window:g} | {r['median']:.2g} "
                      f"| {r['p90']:.2g} | {r['dv_m_s']:.4f}, {r['deta_deg']:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
