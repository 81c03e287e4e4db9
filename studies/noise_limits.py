"""What a noisy learning window can give (issue 15): three estimators on the LINEAR plant.

plant_sim's linearization at 5 deg is the plant (``--plant nonlinear`` for the real one), so
that the nonlinear plant's bias is out of the picture: what fails here fails because of the
sensor noise. One learning window per seed
is recorded through the autopilot's core (the services' code, stepped without the bus: see
``hfa_harness.offline``), on the ``typical`` sensor set scaled, and solved three ways:

- ``irl``: Algorithm 1 as the autopilot runs it (least squares on eq. (26), centered rows).
- ``irl-iv``: eq. (26) with instrumental variables, ``X = (Z^T Theta)^-1 Z^T delta_zz``
  instead of ``Theta^+ delta_zz``: the instruments ``Z`` are the same rows built from the
  design model's closed-loop response to the recorded excitation (through the same
  state-variable filters). They are noise-free by construction, hence uncorrelated with the
  sensor noise in ``Theta``; a wrong model costs efficiency, not consistency.
- ``model-iv``: ``z' = A z + B v`` fitted to the data (weak form over 1 s windows:
  ``-int phi' z = A int phi z + B int phi v``, no point samples) with the same kind of
  instruments, the kinematic rows (h'' = V0 (theta'' - alpha''), theta'' = q', eta'' =
  eta_dot', e' = V') written down rather than fitted, then the LQR-PI of the fit. 80
  parameters instead of eq. (26)'s 52 x 36 operator.

Printed per run: the outcome and the cost gap of the gain against the Riccati answer.
``python -m studies.noise_limits --scale 0.01 --rms 3e-4 1e-3 --seeds 3`` (about 10 s a run);
``--sensitivity`` prints how exactly a model must be known for a given cost gap.
"""

from __future__ import annotations

import argparse
import math
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402

from autopilot.baseline import cost_gap, load_design_model, with_model  # noqa: E402
from autopilot.learning import algorithm1  # noqa: E402
from autopilot.learning.augmented import AugmentedSystem, augment, lqr_pi  # noqa: E402
from autopilot.learning.panels import PanelAccumulator  # noqa: E402
from autopilot.parameters import ParameterStore  # noqa: E402
from autopilot.settings import control_settings  # noqa: E402
from autopilot.z_sources import SVF_DEFAULT_RAD_S  # noqa: E402
from hfa_bus import AutopilotMode, PlantModel  # noqa: E402
from hfa_harness import offline  # noqa: E402
from studies import noise_ladder  # noqa: E402

WEAK_WINDOW_S = 1.0
WEAK_HOP_S = 0.05


def record(scale: float, seed: int, rms: float, window_s: float,
           plant_model: PlantModel = PlantModel.LINEAR, sign: float = 1.0,
           excitation=None) -> dict | None:
    """One learning window through the core: its data, the panels (sub-samples of z and v
    per control step) and the excitation that drove each panel; None if it did not run.
    ``sign`` -1 flies the excitation mirrored (``excitation``: another window's, to mirror
    it; the record's ``excitation`` is the one flown before the sign)."""
    core, plant, settings, model, _ = noise_ladder.steady_vehicle(
        scale, seed, 1, {"EXC_RMS": rms, "IRL_WINDOW": window_s, "IRL_SVF_W": SVF_DEFAULT_RAD_S},
        plant_model)
    if not core.start_learning().accepted:
        return None
    ep = core.episode
    if excitation is not None:
        ep.excitation = excitation
    events: list = []
    add_step, exploration = ep.acc.add_step, ep.exploration

    def recording_add(step, Z, v, h):
        events.append(("panel", step, np.array(Z), np.array(v), h))
        return add_step(step, Z, v, h)

    def recording_exploration(t):
        w = sign * exploration(t)
        events.append(("w", w))
        return w

    ep.acc.add_step, ep.exploration = recording_add, recording_exploration
    job = None
    while core.modes.mode is AutopilotMode.LEARNING and job is None:
        offline.advance(core, plant)
        job = core.pending_solve()
    if job is None:
        return None
    w_last = np.zeros(2)
    panels = []
    for ev in events:  # each panel was driven by the excitation of the step before it
        if ev[0] == "w":
            w_last = ev[1]
        else:
            panels.append((*ev[1:], w_last))
    data, Q, R, K = job.data, job.Q, job.R, job.K0
    return dict(data=data, Q=Q, R=R, K=K, panels=panels, model=model, settings=settings,
                v0_ft_s=float(plant.sim.x[0]), lam=SVF_DEFAULT_RAD_S,
                steps_per_interval=ep.settings.steps_per_interval, excitation=ep.excitation)


def odd_part(plus: dict, minus: dict) -> dict:
    """The odd part ``(d(+w) - d(-w)) / 2`` of two windows flown from the same steady
    flight with mirrored excitations: the plant's even-order response (its quadratic terms,
    the trim's shift) cancels, the linear response stays; the noise of the two adds."""
    out = dict(plus)
    out["panels"] = [(s, (Zp - Zm) / 2, (Vp - Vm) / 2, h, (wp - wm) / 2)
                     for (s, Zp, Vp, h, wp), (_, Zm, Vm, _, wm)
                     in zip(plus["panels"], minus["panels"], strict=True)]
    return out


def instrument_panels(rec: dict) -> list:
    """The design model in closed loop with the gain flown, driven by the recorded
    excitation, through the autopilot's filters F = (lam / (s + lam))^2 on z and v."""
    c = rec["model"].control
    sysm = augment(c.A, c.B, c.C)
    nz, m, lam = sysm.n_z, 2, rec["lam"]
    n = 3 * nz + 2 * m
    F = np.zeros((n, n))
    G = np.zeros((n, m))
    F[:nz, :nz], G[:nz] = sysm.A, sysm.B
    for k, (src, dim) in enumerate(((0, nz), (nz, nz))):  # z -> a -> b (filtered z)
        F[nz + k * nz:nz + (k + 1) * nz, src:src + dim] += lam * np.eye(nz)
        F[nz + k * nz:nz + (k + 1) * nz, nz + k * nz:nz + (k + 1) * nz] -= lam * np.eye(nz)
    o = 3 * nz  # v -> c -> d (filtered v)
    G[o:o + m] = lam * np.eye(m)
    F[o:o + m, o:o + m] = -lam * np.eye(m)
    F[o + m:, o:o + m] = lam * np.eye(m)
    F[o + m:, o + m:] = -lam * np.eye(m)
    h = rec["panels"][0][3]
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = F, G
    E = sla.expm(big * h)
    Ad, Bd = E[:n, :n], E[:n, n:]
    x = np.zeros(n)
    out = []
    for step, Z, _, h_sub, w in rec["panels"]:
        v = -rec["K"] @ x[2 * nz:3 * nz] + w
        Zs = np.empty((Z.shape[0], nz))
        Vs = np.empty((Z.shape[0], m))
        Zs[0], Vs[0] = x[2 * nz:3 * nz], x[o + m:]
        for j in range(1, Z.shape[0]):
            x = Ad @ x + Bd @ v
            Zs[j], Vs[j] = x[2 * nz:3 * nz], x[o + m:]
        out.append((step, Zs, Vs, h_sub))
    return out


def _rows(panels, k: int, n_z: int):
    acc = PanelAccumulator(n_z, 2, k)
    for step, Z, V, h_sub, *_ in panels:
        acc.add_step(step, Z, V, h_sub)
    return acc.data().centered()


def _gap(rec, K) -> float:
    return float(cost_gap(rec["model"], K, rec["settings"])) if K is not None else math.inf


def solve_irl(rec: dict):
    res = algorithm1.solve_policy_iteration(rec["data"], rec["Q"], rec["R"], rec["K"])
    return res.accepted, res.reason, res.K


def solve_irl_iv(rec: dict, inst: list):
    n_z = rec["data"].n_z
    data = _rows(rec["panels"], rec["steps_per_interval"], n_z)
    zdata = _rows(inst, rec["steps_per_interval"], n_z)
    theta = np.hstack([data.I_zz_distinct, data.I_zv])
    zeta = np.hstack([zdata.I_zz_distinct, zdata.I_zv])
    s = np.linalg.norm(theta, axis=0)
    si = np.linalg.norm(zeta, axis=0)
    X = np.linalg.solve((zeta / si).T @ (theta / s), (zeta / si).T @ data.delta_zz) / s[:, None]
    fd = algorithm1.FactoredData(data)
    fd.X_zz, fd.X_zv = X[:fd.q], X[fd.q:]
    res = algorithm1.solve_policy_iteration(data, rec["Q"], rec["R"], rec["K"], factored=fd)
    return res.accepted, res.reason, res.K


def _series(panels):
    Z = [panels[0][1][0]]
    V = [np.broadcast_to(panels[0][2], panels[0][1].shape[:1] + (2,))[0]]
    for _, Zp, Vp, *_ in panels:
        Z.extend(Zp[1:])
        V.extend(np.broadcast_to(Vp, (Zp.shape[0], 2))[1:])
    return np.array(Z), np.array(V), panels[0][3]


def _weak(Z, V, h):
    k, hop = round(WEAK_WINDOW_S / h), round(WEAK_HOP_S / h)
    s = np.arange(k + 1) * h
    phi = np.sin(np.pi * s / WEAK_WINDOW_S) ** 2
    dphi = np.pi / WEAK_WINDOW_S * np.sin(2 * np.pi * s / WEAK_WINDOW_S)
    wq = np.full(k + 1, h)
    wq[[0, -1]] = h / 2
    idx = np.arange(0, Z.shape[0] - k, hop)[:, None] + np.arange(k + 1)[None]
    lhs = -np.einsum("s,nsa->na", wq * dphi, Z[idx])
    reg = np.hstack([np.einsum("s,nsa->na", wq * phi, Z[idx]),
                     np.einsum("s,nsa->na", wq * phi, V[idx])])
    return lhs - lhs.mean(0), reg - reg.mean(0)


def solve_model_iv(rec: dict, inst: list):
    n_z = rec["data"].n_z
    lhs, reg = _weak(*_series(rec["panels"]))
    _, ins = _weak(*_series(inst))
    theta = np.linalg.solve(ins.T @ reg, ins.T @ lhs)  # (n_z + 2, n_z)
    A, B = theta[:n_z].T.copy(), theta[n_z:].T.copy()
    # z = [V', alpha', h', theta', q', eta', eta_dot', e]: kinematics, not fitted
    A[[2, 3, 5, 7]] = 0.0
    B[[2, 3, 5, 7]] = 0.0
    A[2, 3], A[2, 1] = rec["v0_ft_s"], -rec["v0_ft_s"]  # h' = V0 (theta - alpha)
    A[3, 4] = A[5, 6] = A[7, 0] = 1.0
    try:
        K, _ = lqr_pi(AugmentedSystem(A=A, B=B, n=n_z - 1, m=2, p=1), rec["Q"], rec["R"])
    except (ValueError, np.linalg.LinAlgError) as exc:
        return False, f"no LQR-PI for the fit ({exc})", None
    return True, None, K


def sensitivity(rel: float = 0.01, draws: int = 20, seed: int = 0):
    """How exactly must a model be known? Returns ``(one, every)``: the cost gaps of the
    LQR-PI gain of the design model with one entry of (A, B) ``rel`` off, as ``(gap, name)``
    largest first, and with every entry off by ``rel`` times a standard normal (``draws``)."""
    model = load_design_model()
    settings = with_model(control_settings(ParameterStore().values()), model)
    c = model.control
    Q, R = np.diag(settings.q_diag), np.diag(settings.r_diag)

    def gap(A, B):
        return float(cost_gap(model, lqr_pi(augment(A, B, c.C), Q, R)[0], settings))

    names = ("V", "alpha", "h", "theta", "q", "eta", "eta_dot", "delta_ao", "delta_ec")
    one = []
    for i in range(c.A.shape[0]):
        for j in range(c.A.shape[1] + c.B.shape[1]):
            A, B = c.A.copy(), c.B.copy()
            M, col = (A, j) if j < c.A.shape[1] else (B, j - c.A.shape[1])
            if M[i, col] == 0.0:
                continue
            M[i, col] *= 1.0 + rel
            one.append((gap(A, B), f"d{names[i]}'/d{names[j]}"))
    rng = np.random.default_rng(seed)
    every = [gap(c.A * (1 + rel * rng.standard_normal(c.A.shape)),
                 c.B * (1 + rel * rng.standard_normal(c.B.shape))) for _ in range(draws)]
    return sorted(one, reverse=True), every


def _sensitivity_lines(rel: float = 0.01) -> list[str]:
    one, every = sensitivity(rel)
    return [f"one entry {100 * rel:g} % off: " + ", ".join(f"{n} {g:.2g}" for g, n in one[:7]),
            f"every entry {100 * rel:g} % rms off ({len(every)} draws): median "
            f"{np.median(every):.2g}, worst {np.max(every):.2g}"]


def table(scales, rms_values, seeds, window_s: float = 120.0,
          plant_model: PlantModel = PlantModel.LINEAR):
    """Markdown rows (a generator: one line per run as it finishes), header first."""
    yield ("| sensors | excitation rms (rad/s) | seed | Algorithm 1 | eq. (26), IV "
           "| fitted model, IV |")
    yield "| --- | --- | --- | --- | --- | --- |"
    for scale in scales:
        for rms in rms_values:
            for seed in seeds:
                rec = record(scale, seed, rms, window_s, plant_model)
                sensors = "ideal" if scale == 0 else f"typical x {scale:g}"
                head = f"| {sensors} | {rms:g} | {seed} | "
                if rec is None:
                    yield head + "did not start | | |"
                    continue
                inst = instrument_panels(rec)
                cells = []
                for ok, why, K in (solve_irl(rec), solve_irl_iv(rec, inst),
                                   solve_model_iv(rec, inst)):
                    g = _gap(rec, K)
                    cells.append(f"gap {g:.2g}" + ("" if ok else f" (rejected: {why[:32]})"))
                yield head + " | ".join(cells) + " |"


def antithetic_table(scale: float, rms_values, seeds, window_s: float = 62.4,
                     plant_model: PlantModel = PlantModel.NONLINEAR):
    """Markdown rows: the fitted model's gap from +w, from -w, and from their odd part."""
    yield "| sensors | excitation rms (rad/s) | seed | fitted model +w | -w | odd part |"
    yield "| --- | --- | --- | --- | --- | --- |"
    sensors = "ideal" if scale == 0 else f"typical x {scale:g}"
    for rms in rms_values:
        for seed in seeds:
            plus = record(scale, seed, rms, window_s, plant_model)
            minus = None if plus is None else record(scale, seed, rms, window_s, plant_model,
                                                     -1.0, plus["excitation"])
            if minus is None:
                yield f"| {sensors} | {rms:g} | {seed} | did not start | | |"
                continue
            inst = instrument_panels(plus)
            gaps = [_gap(r, solve_model_iv(r, inst)[2]) for r in
                    (plus, minus, odd_part(plus, minus))]
            yield f"| {sensors} | {rms:g} | {seed} | " + " | ".join(
                f"{g:.2g}" for g in gaps) + " |"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.noise_limits", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scale", type=float, nargs="+", default=[0.01])
    ap.add_argument("--rms", type=float, nargs="+", default=[3e-4, 1e-3])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--window", type=float, default=120.0)
    ap.add_argument("--plant", choices=("linear", "nonlinear"), default="linear")
    ap.add_argument("--sensitivity", action="store_true",
                    help="only print how exactly the model must be known")
    ap.add_argument("--antithetic", action="store_true",
                    help="the fitted model from +w, -w and their odd part (first --scale)")
    a = ap.parse_args(argv)
    if a.sensitivity:
        print("\n".join(_sensitivity_lines()))
        return 0
    plant_model = PlantModel.LINEAR if a.plant == "linear" else PlantModel.NONLINEAR
    if a.seeds < 1 or not 1.0 <= a.window <= 240.0:
        ap.error("need --seeds >= 1 and 1 <= --window <= 240")
    if a.antithetic:
        for line in antithetic_table(a.scale[0], a.rms, range(a.seeds), a.window, plant_model):
            print(line, flush=True)
        return 0
    for line in table(a.scale, a.rms, range(a.seeds), a.window, plant_model):
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
