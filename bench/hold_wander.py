"""How far the hold alone moves the dihedral on noisy sensors, and what the hold filter does.

No excitation, the factory gain at 5 deg, ``typical`` sensors, seeded:

- the linear closed loop (the design model, exact discretization, the law of
  ``autopilot.core`` in its two forms: the measured derivatives, or ``HOLD_EST 1``'s
  filter), with one channel's noise cut to 1/100 at a time to show which channel drives
  the wander;
- the nonlinear plant through the autopilot's and the plant's cores in one loop
  (``bench.noise_ladder.steady_vehicle``), from trim, after the steady wait.

    python -m bench.hold_wander [--seconds 150] [--seeds 6] [--channels]
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy.linalg import expm

from autopilot import hold_estimator as he
from autopilot.baseline import load_design_model, with_model
from autopilot.parameters import ParameterStore
from autopilot.settings import control_settings
from bench import noise_ladder, offline
from hfa_bus.units import M_TO_FT
from plant_sim.sensors import CHANNEL_NAMES, TYPICAL

H_S = 0.01
CHANNELS = ("airspeed", "alpha", "altitude", "theta", "q", "eta", "eta_dot", "d_airspeed",
            "d_altitude")
"""The channels ``typical`` measures (the 7 states, V', h'), in the filter's order."""
_SI_TO_FT = {"airspeed": M_TO_FT, "altitude": M_TO_FT, "d_airspeed": M_TO_FT,
             "d_altitude": M_TO_FT}


def typical_std_imperial() -> np.ndarray:
    """``typical``'s noise std per channel of :data:`CHANNELS`, in the model's units."""
    assert set(CHANNELS) <= set(CHANNEL_NAMES)
    return np.array([TYPICAL.channels[c].std * _SI_TO_FT.get(c, 1.0) for c in CHANNELS])


def linear_wander(std: np.ndarray, filtered: bool, seconds: float, seed: int) -> np.ndarray:
    """The dihedral (deg) of the linear closed loop, every step after the first 20 s."""
    model = load_design_model()
    values = ParameterStore().values()
    K = with_model(control_settings(values), model).factory_K
    A, B = model.A, model.B
    M = np.zeros((11, 11))
    M[:7, :7], M[:7, 7:9], M[7:9, 9:] = A, B, np.eye(2)
    E = expm(M * H_S)  # x and u over one step with the rate v held (the plant ramps)
    rng = np.random.default_rng(seed)
    est = he.HoldEstimator(A, B) if filtered else None
    missing = (1 << 1) | (1 << 4) | (1 << 6)
    s, v = np.zeros(9), np.zeros(2)
    out = []
    for _ in range(int(seconds / H_S)):
        x, u = s[:7], s[7:]
        x_dot = A @ x + B @ u
        y = x + rng.normal(0.0, 1.0, 7) * std[:7]
        yd = np.full(7, np.nan)
        yd[0] = x_dot[0] + rng.normal() * std[7]
        yd[2] = x_dot[2] + rng.normal() * std[8]
        yd[3], yd[5] = y[4], y[6]
        w = est.update(y, yd, v, missing, H_S) if est is not None else None
        if w is None:  # the measured derivatives (alpha', q', eta_dot' exact here)
            z = np.concatenate([x_dot, [x[0] + rng.normal() * std[0]]])
            z[0], z[2] = yd[0], yd[2]
        else:
            z = np.concatenate([w, [est.airspeed_ft_s]])
        v = -(K @ z)
        s = E[:9, :9] @ s + E[:9, 9:] @ v
        out.append(math.degrees(s[5]))
    return np.array(out[int(20.0 / H_S):])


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
    p = argparse.ArgumentParser(prog="python -m bench.hold_wander",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=150.0)
    p.add_argument("--seeds", type=int, default=6)
    p.add_argument("--channels", action="store_true",
                   help="also the linear loop with each channel's noise cut to 1/100")
    args = p.parse_args(argv)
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


if __name__ == "__main__":
    raise SystemExit(main())
