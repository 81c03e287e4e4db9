"""The noise ladder through the real services (issue 15's acceptance conditions).

What ``studies.noise_ladder`` measures with the cores in one loop, measured here with the
plant and the autopilot as two processes over zenoh (lockstep), learning started over
MAVLink: one plant per seed (``--sensors typical --sensor-scale S --seed N``, ``ideal`` at
0), nonlinear, 5 deg, the autopilot's defaults, one run from the start gain. The gap is
judged against plant_sim's linearization (``campaigns.Judge``), the excursions are the
plant's ground truth from trim between the learning command and its final answer.

    python -m studies.noise_ladder_services --scales 0 0.01 0.1 1 --seeds 10 [--algorithm 2]
    python -m studies.noise_ladder_services --scales 0.01 0.1 1 --method oe

``--method oe`` sets ``IRL_METHOD`` 1 over MAVLink before the run: output error on two
mirrored windows (``autopilot.learning.antithetic``; about 9 simulated minutes a run).
``--set HOLD_EST=1`` (repeatable) sets any other parameter first: the hold's Kalman filter.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

from pymavlink import mavutil

from hfa_bus.units import FT_TO_M
from hfa_harness.campaigns import Judge, learn, read_gain, stored_gain
from hfa_harness.system import flying_system
from plant_sim.trim import trim_at
from studies.noise_ladder import SCALES, LadderRun, summary_rows

INSTANCE = 125  # no port shared with the tests' or the other benches' (mavlink/links.py)
ETA_DEG = 5.0


METHODS = {"irl": 0, "oe": 1}
"""``--method``: the value of ``IRL_METHOD``."""


def one_run(tmp: Path, scale: float, seed: int, algorithm: int = 1,
            judge: Judge | None = None, eta_deg: float = ETA_DEG,
            instance: int = INSTANCE, method: str = "irl",
            params: dict[str, float] | None = None) -> LadderRun:
    judge = judge or Judge(algorithm=algorithm)
    run_dir = tmp / f"a{algorithm}-{method}-s{scale:g}-{seed}"
    run_dir.mkdir(parents=True, exist_ok=True)
    state = run_dir / "state"
    sensors = (("--sensors", "typical", "--sensor-scale", f"{scale:g}") if scale > 0
               else ("--sensors", "ideal"))
    plant_args = ("--sync", "lockstep", "--eta-deg", f"{eta_deg:g}", "--seed", str(seed),
                  *sensors, *(("--measurement", "output") if algorithm == 2 else ()))
    autopilot_args = ("--algorithm", str(algorithm)) if algorithm == 2 else ()
    with flying_system(run_dir, state, instance, plant_args=plant_args,
                       autopilot_args=autopilot_args) as (_svc, obs, gcs):
        if METHODS[method]:
            assert gcs.set_param("IRL_METHOD", METHODS[method]) == METHODS[method]
        for name, value in (params or {}).items():
            assert gcs.set_param(name, value) == value, f"{name} not set"
        t0 = obs.sim_time()
        ack, text, _waited = learn(gcs, obs, max_wait_sim_s=300.0,
                                   run_timeout_s=3600.0 if METHODS[method] else 600.0)
        t1 = obs.sim_time()
        applied = ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
        if algorithm == 1:
            K = read_gain(gcs) if gcs.get_param("IRL_K_VALID") else judge.start_gain()
        else:
            K = stored_gain(state)
            K = judge.start_gain() if K is None else K
        rows = [r for r in list(obs.rows) if t0 <= r.time_ns * 1e-9 <= t1]
        span = obs.excitation_span(t0, t1)
    refused = ack.result == mavutil.mavlink.MAV_RESULT_DENIED
    reason = text.removeprefix("learning ").removeprefix("rejected: ")  # its words, whole
    outcome = ("applied" if applied else f"{'refused' if refused else 'rejected'}: {reason}")
    # from the trim, over the whole run (steady waits, excitation, solve): an upper bound
    x_trim = trim_at(math.radians(eta_deg)).x
    dv = max((abs(r.airspeed_m_s - x_trim[0] * FT_TO_M) for r in rows), default=0.0)
    deta = max((abs(r.eta_rad - x_trim[5]) for r in rows), default=0.0)
    # while the excitation ran (a superset: the statuses around it), from where it started
    exc = [r for r in rows if span and span[0] <= r.time_ns * 1e-9 <= span[1]]
    in_exc = (max(abs(r.eta_rad - exc[0].eta_rad) for r in exc) if exc else math.nan)
    in_exc_trim = (max(abs(r.eta_rad - x_trim[5]) for r in exc) if exc else math.nan)
    return LadderRun(scale, seed, outcome, judge.gap(K, eta_deg), float(dv),
                     math.degrees(deta), math.degrees(in_exc), math.degrees(in_exc_trim))


def ladder(scales=SCALES, seeds=range(10), algorithm: int = 1, on_run=None,
           method: str = "irl", instance: int = INSTANCE,
           params: dict[str, float] | None = None) -> list[LadderRun]:
    judge = Judge(algorithm=algorithm)
    runs = []
    with tempfile.TemporaryDirectory(prefix="hfa-noise-services-") as tmp:
        for scale in scales:
            for seed in seeds:
                run = one_run(Path(tmp), scale, seed, algorithm, judge, method=method,
                              instance=instance, params=params)
                runs.append(run)
                if on_run is not None:
                    on_run(run)
    return runs


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.noise_ladder_services",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--scales", type=float, nargs="+", default=list(SCALES))
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--algorithm", type=int, choices=(1, 2), default=1)
    p.add_argument("--method", choices=tuple(METHODS), default="irl",
                   help="irl: the paper's (default); oe: output error (Algorithm 1)")
    p.add_argument("--first-seed", type=int, default=0)
    p.add_argument("--instance", type=int, default=INSTANCE,
                   help="MAVLink instance (ports); two ladders at once need two")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="an autopilot parameter set over MAVLink before the run "
                        "(e.g. HOLD_EST=1); repeatable")
    args = p.parse_args(argv)
    params = {}
    for item in args.set:
        name, sep, value = item.partition("=")
        try:
            params[name.strip().upper()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not name.strip():
            p.error(f"--set takes NAME=VALUE with a number, got {item!r}")
    if args.method == "oe" and args.algorithm != 1:
        p.error("--method oe learns on full state: --algorithm 1")
    if (any(not (math.isfinite(s) and s >= 0) for s in args.scales) or args.seeds < 1
            or args.first_seed < 0 or not 0 <= args.instance <= 255):
        p.error("scales must be finite and >= 0, seeds >= 1, --first-seed >= 0, "
                "--instance in 0..255")

    def show(r: LadderRun) -> None:
        print(f"scale {r.scale:g} seed {r.seed}: {r.outcome[:160]}, gap {r.gap:.2e}, "
              f"V {r.airspeed_excursion_m_s:.3f} m/s, eta {r.dihedral_excursion_deg:.3f} deg "
              f"from trim, in the excitation {r.dihedral_in_excitation_deg:.3f} deg from its "
              f"start and {r.dihedral_in_excitation_from_trim_deg:.3f} from trim", flush=True)

    runs = ladder(args.scales, range(args.first_seed, args.first_seed + args.seeds),
                  args.algorithm, on_run=show, method=args.method, instance=args.instance,
                  params=params)
    print("| sensors | applied | gap median | gap worst | V exc. (m/s) | eta exc. (deg) "
          "| reasons |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    print("\n".join(summary_rows(runs)))
    for scale in sorted({r.scale for r in runs}):
        excited = [r for r in runs
                   if r.scale == scale and math.isfinite(r.dihedral_in_excitation_deg)]
        print(f"scale {scale:g}: dihedral in the excitation at most "
              f"{max(r.dihedral_in_excitation_deg for r in excited):.3f} deg from its start, "
              f"{max(r.dihedral_in_excitation_from_trim_deg for r in excited):.3f} from trim "
              f"({len(excited)} runs excited)" if excited
              else f"scale {scale:g}: no excitation ran")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
