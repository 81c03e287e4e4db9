"""How far the hold alone moves the dihedral on noisy sensors, and what the hold filter does.

No excitation, the factory gain at 5 deg, ``typical`` sensors, seeded:

- the linear closed loop (the design model, exact discretization, the law of
  ``autopilot.core`` in its two forms: the measured derivatives, or ``HOLD_EST 1``'s
  filter), with one channel's noise cut to 1/100 at a time to show which channel drives
  the wander;
- the nonlinear plant through the autopilot's and the plant's cores in one loop
  (``studies.noise_ladder.steady_vehicle``), from trim, after the steady wait.

    python -m studies.hold_wander [--seconds 150] [--seeds 6] [--channels]
    python -m studies.hold_wander --transfer   # why: the closed loop's slow pair
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from autopilot import hold_estimator as he
from autopilot.baseline import factory_gain, load_design_model
from hfa_harness import offline
from plant_sim.boundary import STATE_TO_SI
from plant_sim.sensors import CHANNEL_NAMES, TYPICAL
from studies import noise_ladder

H_S = 0.01
CHANNELS = ("airspeed", "alpha", "altitude", "theta", "q", "eta", "eta_dot", "d_airspeed",
            "d_altitude")
"""The channels ``typical`` measures (the 7 states, V', h'), in the filter's order."""
MISSING = sum(1 << i for i in TYPICAL.missing_derivatives())
"""``typical``'s derivatives not measured (alpha', q', eta_dot'), as ``Sensors`` flags them."""


def typical_std_imperial() -> np.ndarray:
    """``typical``'s noise std per channel of :data:`CHANNELS`, in the model's units."""
    slots = [CHANNEL_NAMES.index(c) for c in CHANNELS]  # slot j is state j % 7 or its x'
    return np.array([TYPICAL.channels[CHANNEL_NAMES[j]].std / STATE_TO_SI[j % 7]
                     for j in slots])


def readings(rng, x, x_dot, std):
    """What sensors of noise ``std`` (:data:`CHANNELS`) publish for the true ``x``, ``x'``
    (NaN: not measured; theta' and eta' are the q and eta_dot gyros' readings)."""
    y = x + rng.normal(0.0, 1.0, 7) * std[:7]
    yd = np.full(7, np.nan)
    yd[0] = x_dot[0] + rng.normal() * std[7]
    yd[2] = x_dot[2] + rng.normal() * std[8]
    yd[3], yd[5] = y[4], y[6]
    return y, yd


@dataclass
class LinearStep:
    """One step of :func:`linear_flight`: the truth, the readings, the filter and its z."""

    k: int
    x: np.ndarray
    x_dot: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    est: he.HoldEstimator
    w: np.ndarray | None
    """The filter's step (the law's x'), None until it runs."""
    s: np.ndarray
    """The deviation [x; u] from the model's trim after the step's rate was applied."""


def linear_flight(model, std, seconds: float, seed: int, law, trim=None):
    """The design model (exact discretization: u ramps at the rate v over each step) read
    by sensors of noise ``std`` and filtered by a ``HoldEstimator``; every step the rate is
    ``law(step)`` (the 2 design inputs' v; ``step`` a :class:`LinearStep`), and the step is
    yielded once v has moved the model. ``trim`` (absolute states) is added to what the
    sensors read (the filter works on absolute values)."""
    A, B = model.A, model.B
    M = np.zeros((11, 11))
    M[:7, :7], M[:7, 7:9], M[7:9, 9:] = A, B, np.eye(2)
    E = expm(M * H_S)
    rng = np.random.default_rng(seed)
    est = he.HoldEstimator(A, B)
    trim = np.zeros(7) if trim is None else np.asarray(trim, float)
    s, v = np.zeros(9), np.zeros(2)
    for k in range(int(seconds / H_S)):
        x, x_dot = trim + s[:7], A @ s[:7] + B @ s[7:]
        y, yd = readings(rng, x, x_dot, std)
        w = est.update(y, yd, v, MISSING, H_S)  # v: the rate over the step that ended
        step = LinearStep(k, x, x_dot, y, yd, est, w, s)
        v = np.asarray(law(step), float)
        s = E[:9, :9] @ s + E[:9, 9:] @ v
        step.s = s
        yield step


def linear_wander(std: np.ndarray, filtered: bool, seconds: float, seed: int) -> np.ndarray:
    """The dihedral (deg) of the linear closed loop, every step after the first 20 s: the
    law of ``autopilot.core`` on the filter's z, or on the measured derivatives (alpha',
    q', eta_dot' exact here)."""
    model = load_design_model()
    K = factory_gain(model)
    rng = np.random.default_rng(seed + 1_000_003)  # the unfiltered law's own pitot reading

    def law(st: LinearStep) -> np.ndarray:
        if filtered and st.w is not None:
            z = np.concatenate([st.w, [st.est.airspeed_ft_s]])
        else:
            z = np.concatenate([st.x_dot, [st.x[0] + rng.normal() * std[0]]])
            z[0], z[2] = st.yd[0], st.yd[2]
        return -(K @ z)

    out = [math.degrees(st.s[5]) for st in linear_flight(model, std, seconds, seed, law)]
    return np.array(out[int(20.0 / H_S):])


def closed_loop(model, K) -> np.ndarray:
    """The linear closed loop's matrix on ``s = [x - x_eq; integral of e]`` (8 x 8): the
    design model under ``u = -K_x x - K_i int(V - V_ref)``, the position form of the
    velocity-form law (seed paper eq. (20))."""
    A, B = model.A, model.B
    Acl = np.zeros((8, 8))
    Acl[:7, :7] = A - B @ K[:, :7]
    Acl[:7, 7:] = -B @ K[:, 7:8]
    Acl[7, 0] = 1.0
    return Acl


def dihedral_per_estimate_error(model, K, omega_rad_s: float) -> np.ndarray:
    """|eta / e_k| at ``omega_rad_s`` (deg per unit of state k, imperial), k = 0..6: how
    far the dihedral moves per unit error of the law's estimate of each state, a sine at
    that frequency (an airspeed error also enters the integral of e)."""
    Acl = closed_loop(model, K)
    Bd = np.zeros((8, 7))
    Bd[:7, :] = -model.B @ K[:, :7]  # u = -K_x (x + e_x): the law acts on the estimate
    Bd[7, 0] = 1.0                    # and integrates the estimated airspeed's error
    G = np.linalg.solve(1j * omega_rad_s * np.eye(8) - Acl, Bd)
    return np.degrees(np.abs(G[5]))


def nonlinear_wander(hold_est: int, seconds: float, seed: int) -> np.ndarray:
    core, plant, _s, _m, x_trim = noise_ladder.steady_vehicle(1.0, seed, 1,
                                                              {"HOLD_EST": hold_est})
    de = np.empty(int(seconds / H_S))
    for k in range(len(de)):
        offline.step(core, plant)
        de[k] = math.degrees(plant.sim.x[5] - x_trim[5])
    return de


def _rms(d: np.ndarray) -> float:
    return float(np.sqrt(np.mean(d * d)))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.hold_wander",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=150.0)
    p.add_argument("--seeds", type=int, default=6)
    p.add_argument("--channels", action="store_true",
                   help="also the linear loop with each channel's noise cut to 1/100")
    p.add_argument("--transfer", action="store_true",
                   help="only the closed loop's poles and the dihedral per unit estimate "
                        "error by state and frequency (no simulation)")
    args = p.parse_args(argv)
    if args.transfer:
        _print_transfer()
        return 0
    if not (math.isfinite(args.seconds) and 30.0 <= args.seconds <= 3600.0) or args.seeds < 1:
        p.error("--seconds in 30..3600, --seeds >= 1")
    std = typical_std_imperial()
    seeds = range(args.seeds)
    for filtered in (False, True):
        rms = [_rms(linear_wander(std, filtered, args.seconds + 20.0, s)) for s in seeds]
        print(f"linear, {'hold filter' if filtered else 'measured derivatives'}: dihedral rms "
              + ", ".join(f"{r:.3f}" for r in rms) + " deg", flush=True)
    if args.channels:
        for i, name in enumerate(CHANNELS):
            cut = std.copy()
            cut[i] *= 0.01
            print(f"linear, hold filter, {name} noise / 100: dihedral rms "
                  f"{_rms(linear_wander(cut, True, args.seconds + 20.0, 0)):.3f} deg",
                  flush=True)
    for hold_est in (0, 1):
        runs = [nonlinear_wander(hold_est, args.seconds, s) for s in seeds]
        print(f"nonlinear, {'hold filter' if hold_est else 'measured derivatives'}: dihedral "
              "from trim, max/rms " + ", ".join(f"{np.abs(d).max():.2f}/{_rms(d):.2f}"
                                               for d in runs) + " deg", flush=True)
    return 0


def _print_transfer() -> None:
    model = load_design_model()
    K = factory_gain(model)
    poles = sorted(np.linalg.eigvals(closed_loop(model, K)), key=lambda p: abs(p.real))
    print("closed-loop poles (rad/s): " + ", ".join(f"{p.real:.4f}{p.imag:+.4f}j"
                                                   for p in poles if p.imag >= 0))
    names = ("V ft/s", "alpha rad", "h ft", "theta rad", "q rad/s", "eta rad",
             "eta_dot rad/s")
    print("dihedral (deg) per unit estimate error: " + " | ".join(names))
    for w in (0.0, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0):
        g = dihedral_per_estimate_error(model, K, w)
        print(f"  {w:5.2f} rad/s: " + "  ".join(f"{x:.3g}" for x in g))


if __name__ == "__main__":
    raise SystemExit(main())
