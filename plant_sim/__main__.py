"""Command line of the plant: trim, linearize, sweep (and the plant service, ``run``).

    python -m plant_sim trim --eta-deg 5 [--json] [--variant sim-vfa|geometric] [--free-alpha]
    python -m plant_sim linearize --eta-deg 5 [--json]
    python -m plant_sim sweep --eta-deg 0:40:1 [--json] [--plot FILE.png]
    python -m plant_sim run [--sync lockstep|realtime] [--measurement full|output] ...

Bad input prints one line on stderr and exits with code 2; a trim that does
not converge exits 3 with its residual.
"""

from __future__ import annotations

import os
import sys

# One BLAS thread before numpy loads: the solves are small, and OpenBLAS's default
# threading on this 2-core machine made them 10-30x slower (36 ms vs 1.3 ms measured).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# Hand the GIL over every 0.5 ms (default 5 ms): the bus callbacks run on zenoh's threads and
# the service loop waits on them; zenoh-notes measured 5 ms callback delays behind a busy
# thread at the default, under 1 ms with this.
sys.setswitchinterval(0.0005)

import argparse
import json
import math

import numpy as np

from plant_sim.linearize import DESIGN_INPUT_NAMES, DESIGN_STATE_NAMES, design_model
from plant_sim.params import DEFAULT_PARAMS, INPUT_NAMES, STATE_NAMES, Variant
from plant_sim.trim import TrimError, check_eta, trim_at, trim_free_alpha


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _eta_deg(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    try:
        check_eta(math.radians(value))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value


def _variant(text: str) -> Variant:
    try:
        return Variant.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _fmt_matrix(name: str, m: np.ndarray, rows, cols) -> str:
    lines = [f"{name} ({m.shape[0]}x{m.shape[1]}):", "  " + " ".join(f"{c:>14s}" for c in cols)]
    for r, row in zip(rows, m, strict=True):
        lines.append(f"  {r:14s}" + "".join(f"{v:15.6g}" for v in row))
    return "\n".join(lines)


def _fmt_poles(p) -> str:
    return ", ".join(f"{v.real:.6g}{v.imag:+.6g}j" if v.imag else f"{v.real:.6g}" for v in p)


def _cmd_trim(args) -> int:
    params = DEFAULT_PARAMS.with_variant(args.variant)
    eta = math.radians(args.eta_deg)
    tp = trim_free_alpha(eta, params) if args.free_alpha else trim_at(eta, params)
    if args.json:
        print(json.dumps(tp.as_dict(), indent=2))
        return 0
    print(f"trim at eta = {args.eta_deg:g} deg ({params.variant.value}; residual "
          f"{tp.residual:.2e}, {tp.iterations} Newton iterations)")
    for n, v in zip(STATE_NAMES, tp.x, strict=True):
        print(f"  {n:16s} {v:16.10g}")
    for n, v in zip(INPUT_NAMES, tp.u, strict=True):
        extra = f"  ({math.degrees(v):.5f} deg)" if n.endswith("_rad") else ""
        print(f"  {n:16s} {v:16.10g}{extra}")
    if not tp.within_limits:
        print("  warning: trim inputs exceed the actuator position limits")
    return 0


def _cmd_linearize(args) -> int:
    params = DEFAULT_PARAMS.with_variant(args.variant)
    dm = design_model(math.radians(args.eta_deg), params)
    if args.json:
        print(json.dumps(dm.as_dict(), indent=2))
        return 0
    print(f"linearization at eta = {args.eta_deg:g} deg ({params.variant.value})")
    print(_fmt_matrix("A_p", dm.A, DESIGN_STATE_NAMES, DESIGN_STATE_NAMES))
    print(_fmt_matrix("B_p", dm.B, DESIGN_STATE_NAMES, DESIGN_INPUT_NAMES))
    print(_fmt_matrix("C_p", dm.C, ("V_ft_s",), DESIGN_STATE_NAMES))
    print("poles of A_p:", _fmt_poles(dm.poles()))
    print(_fmt_matrix("A (7-state)", dm.A_full, STATE_NAMES, STATE_NAMES))
    print(_fmt_matrix("B (7-state)", dm.B_full, STATE_NAMES, INPUT_NAMES))
    print("poles of A (7-state):", _fmt_poles(dm.poles_full()))
    return 0


def _cmd_sweep(args) -> int:
    from plant_sim.sweep import parse_eta_range_deg, sweep

    params = DEFAULT_PARAMS.with_variant(args.variant)
    try:
        etas = parse_eta_range_deg(args.eta_deg)
    except ValueError as exc:
        print(f"plant_sim sweep: error: {exc}", file=sys.stderr)
        return 2
    result = sweep(etas, params)
    if args.plot:
        from plant_sim.plots import plot_sweep

        plot_sweep(result, args.plot)
    if args.json:
        print(json.dumps(result.as_dict(), indent=2))
        return 0
    print(f"{'eta_deg':>8s} {'T_lbf':>10s} {'d_ao_deg':>9s} {'d_ec_deg':>9s} {'d_eo_deg':>9s}"
          f" {'max_Re':>10s}  dominant poles")
    for p in result.points:
        u = p.model.u_trim
        poles = p.model.poles()
        dom = poles[np.abs(poles) < 1.5]
        print(f"{math.degrees(p.eta_rad):8.3f} {u[0]:10.4f} {math.degrees(u[2]):9.4f} "
              f"{math.degrees(u[3]):9.4f} {math.degrees(u[4]):9.4f} {p.max_real_part:10.5f}  "
              f"{_fmt_poles(dom)}")
    first = result.first_unstable_eta_rad
    print("first unstable eta:", "none in range" if first is None
          else f"{math.degrees(first):.4f} deg (bisection)")
    if args.plot:
        print(f"plot written to {args.plot}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m plant_sim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, helptext in (("trim", "trim at one dihedral"),
                           ("linearize", "linearize at one dihedral's trim")):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("--eta-deg", type=_eta_deg, default=5.0, help="dihedral (deg, 0..40)")
        p.add_argument("--json", action="store_true", help="JSON output")
        p.add_argument("--variant", type=_variant, default=Variant.SIM_VFA,
                       help="model variant: sim-vfa (default) or geometric")
        if name == "trim":
            p.add_argument("--free-alpha", action="store_true",
                           help="level-flight trim with alpha free and delta_ao = 0")
    p = sub.add_parser("sweep", help="trim and poles over a dihedral range")
    p.add_argument("--eta-deg", default="0:40:1", help="start:stop:step in degrees")
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", metavar="FILE.png", help="write the Fig. 3/4 style plot")
    p.add_argument("--variant", type=_variant, default=Variant.SIM_VFA)
    from plant_sim.run_cli import add_run_arguments

    add_run_arguments(sub.add_parser("run", help="the plant service on zenoh"))
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from plant_sim.run_cli import run

    handlers = {"trim": _cmd_trim, "linearize": _cmd_linearize, "sweep": _cmd_sweep, "run": run}
    try:
        return handlers[args.command](args)
    except TrimError as exc:
        print(f"python -m plant_sim {args.command}: error: {exc}", file=sys.stderr)
        return 3
    except BrokenPipeError:  # e.g. piped into `head`: not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    from hfa_bus.stopping import exit_process

    exit_process(main())  # without Python's module teardown: a bounded stop (see there)
