"""Command line of the autopilot.

    python -m autopilot run [--vehicle vfa1] [--state-dir DIR] [--connect EP] [--listen EP]
                            [--instance N] [--mavlink-host H] [--no-mavlink] [--algorithm 1|2]
    python -m autopilot sitl [--algorithm 1|2] [...]   # plant + autopilot + MAVLink: the emulator
    python -m autopilot fleet --vehicles N [--first-instance N] [--router-port P]
                              [--router-connect EP] [--role all|plants|autopilots]
                              # N vehicles, one router (also: make run ARGS="--vehicles N")

Options default from ``HFA_*`` environment variables (for docker-compose). Bad input
prints one line and exits 2.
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
import logging


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _add_common(p: argparse.ArgumentParser) -> None:
    env = os.environ.get
    p.add_argument("--vehicle", default=env("HFA_VEHICLE", "vfa1"))
    p.add_argument("--state-dir", default=env("HFA_STATE_DIR", "state"),
                   help="parameters, learned gain and learning data live here")
    p.add_argument("--algorithm", type=int, choices=(1, 2), default=None,
                   help="1 full state, 2 output feedback (sets IRL_ALGO)")
    p.add_argument("--model", default=env("HFA_DESIGN_MODEL"),
                   help="design model JSON for the baseline (plant_sim linearize --json)")
    p.add_argument("--instance", type=int, default=int(env("HFA_INSTANCE", "0")))
    p.add_argument("--mavlink-host", default=env("HFA_MAVLINK_BIND", "127.0.0.1"),
                   help="address the MAVLink links bind to and send to")
    p.add_argument("--no-mavlink", action="store_true")
    p.add_argument("--tlog", default=env("HFA_TLOG"), help="record all MAVLink traffic")
    p.add_argument("--signing-key", default=env("HFA_SIGNING_KEY"),
                   help="key file: require MAVLink 2 signed commands")
    p.add_argument("--seed", type=int, default=0, help="excitation seed")
    p.add_argument("--method-plugin", action="append", default=[], metavar="MODULE:ATTR",
                   help="register a learning method (autopilot.methods; repeatable)")


def build_parser() -> argparse.ArgumentParser:
    env = os.environ.get
    parser = _Parser(prog="python -m autopilot", description="HFA SITL autopilot")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="the autopilot service (zenoh + MAVLink)")
    _add_common(run)
    run.add_argument("--zenoh-mode", default=env("HFA_ZENOH_MODE", "peer"))
    run.add_argument("--connect", default=env("HFA_ZENOH_CONNECT", ""))
    run.add_argument("--listen", default=env("HFA_ZENOH_LISTEN", ""))
    sitl = sub.add_parser("sitl", help="plant + autopilot + MAVLink on loopback (make run)")
    _add_common(sitl)
    sitl.add_argument("--zenoh-port", type=int, default=7447)
    sitl.add_argument("--measurement", choices=("full", "output"), default=None,
                      help="plant sensors (default: full for algorithm 1, output for 2)")
    sitl.add_argument("--speed", type=float, default=1.0, help="plant sim-time speed factor")
    sitl.add_argument("--vehicles", type=int, default=1,
                      help="more than 1: that many vehicles, as `fleet --vehicles N` "
                           "(first instance --instance, router port --zenoh-port)")
    _add_fleet(sub, env)
    return parser


def _endpoints(text: str) -> tuple[str, ...]:
    return tuple(e.strip() for e in text.split(",") if e.strip())


def install_stop_signals():
    """SIGINT/SIGTERM stop the autopilot from a watcher thread (``hfa_bus.stopping``: a
    handler that took the service's locks could hang for good). Left installed until the
    process exits, so a late signal never meets Python's default handlers mid-cleanup."""
    from hfa_bus.stopping import SERVICE_EXIT_AFTER_S, StopSignals

    return StopSignals(exit_after_s=SERVICE_EXIT_AFTER_S, prog="python -m autopilot").install()


def _serve(args, zconf, stops=None) -> int:
    from autopilot.app import build_autopilot
    from autopilot.mavlink.links import LinkPlan
    from autopilot.mavlink.signing import SigningKeyError, load_key
    from hfa_bus import BusOpenError, open_with_retry

    try:
        plan = None if args.no_mavlink else LinkPlan.for_instance(args.instance,
                                                                   args.mavlink_host)
        key = load_key(args.signing_key) if args.signing_key else None
    except (ValueError, SigningKeyError) as exc:
        print(f"python -m autopilot: error: {exc}", file=sys.stderr)
        return 2
    stops = stops or install_stop_signals()
    try:
        bus = open_with_retry(zconf, timeout_s=30.0, should_stop=lambda: stops.requested)
    except BusOpenError as exc:
        print(f"python -m autopilot: {exc}", file=sys.stderr)
        return 1
    try:
        app = build_autopilot(bus, args.vehicle, args.state_dir, model_path=args.model,
                              algorithm=args.algorithm, mavlink_plan=plan,
                              tlog_path=args.tlog, signing_key=key, seed=args.seed,
                              solver_process=True,
                              method_plugins=tuple(args.method_plugin))
    except (ValueError, OSError) as exc:
        bus.close()
        print(f"python -m autopilot: error: {exc}", file=sys.stderr)
        return 2
    stops.add(app.service.stop)  # at once if a signal came during start-up
    if plan is not None:
        print(f"autopilot {args.vehicle}: MAVLink {plan.describe()}", flush=True)
    try:
        app.service.run()
    finally:
        app.close()
        bus.close()
    return 0


def _run(args) -> int:
    from hfa_bus import ZenohConfig

    try:
        zconf = ZenohConfig(mode=args.zenoh_mode, connect=_endpoints(args.connect),
                            listen=_endpoints(args.listen))
    except ValueError as exc:
        print(f"python -m autopilot run: error: {exc}", file=sys.stderr)
        return 2
    return _serve(args, zconf)


def _add_fleet(sub, env) -> None:
    f = sub.add_parser("fleet", help="N vehicles (plant + autopilot each) on one zenoh router")
    f.add_argument("--vehicles", type=int, default=int(env("HFA_VEHICLES", "2")))
    f.add_argument("--first-instance", type=int, default=0,
                   help="MAVLink instance of the first vehicle (the others follow, apart)")
    f.add_argument("--router-port", type=int, default=7447)
    f.add_argument("--router-host", default="127.0.0.1",
                   help="address this host's router listens on (0.0.0.0: reachable from "
                        "other hosts' routers)")
    f.add_argument("--router-connect", action="append", default=[], metavar="ENDPOINT",
                   help="another host's zenoh router to mesh with (repeatable)")
    f.add_argument("--role", choices=("all", "plants", "autopilots"), default="all",
                   help="this host runs the plants, the autopilots, or both")
    f.add_argument("--algorithm", type=int, choices=(1, 2), default=None)
    f.add_argument("--state-dir", default=env("HFA_STATE_DIR", "state"))


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO,
                        format="%(asctime)s autopilot %(levelname)s %(message)s")
    if args.command == "run":
        return _run(args)
    if args.command == "sitl" and args.vehicles != 1:  # make run ARGS="--vehicles 10"
        args = argparse.Namespace(
            command="fleet", vehicles=args.vehicles, first_instance=args.instance,
            router_port=args.zenoh_port, router_host="127.0.0.1", router_connect=[], role="all",
            algorithm=args.algorithm, state_dir=args.state_dir)
    if args.command == "fleet":
        from autopilot.fleet import run_fleet

        return run_fleet(args, install_stop_signals)
    from autopilot.sitl import run_sitl

    return run_sitl(args, _serve, install_stop_signals)


if __name__ == "__main__":
    from hfa_bus.stopping import exit_process

    exit_process(main())  # without Python's module teardown: a bounded stop (see there)
