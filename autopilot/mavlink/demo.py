"""``python -m autopilot.mavlink.demo``: the MAVLink endpoint on a FakeVehicle.

For manual and client testing until the real autopilot service plugs in. Runs until SIGINT or
SIGTERM (or ``--duration-s``). Exit 2 with a one-line message on bad arguments or a busy port.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time

from autopilot.mavlink.endpoint import EndpointConfig
from autopilot.mavlink.links import LinkPlan
from autopilot.mavlink.server import MavlinkServer
from autopilot.mavlink.signing import SigningKeyError, load_key
from autopilot.mavlink.telemetry import Origin
from autopilot.mavlink.vehicle import FakeVehicle, ThreadSafeVehicle
from autopilot.parameters import ParameterStore
from autopilot.state_store import StateStore
from hfa_bus.stopping import SERVICE_EXIT_AFTER_S, StopSignals

STEP_S = 0.02  # the fake vehicle runs at 50 Hz


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m autopilot.mavlink.demo", description=__doc__)
    p.add_argument("--instance", type=int, default=0, help="N: system id N+1, ports shifted")
    p.add_argument("--host", default="127.0.0.1", help="address to bind and send to")
    p.add_argument("--tlog", default=None, help="write all MAVLink traffic to this .tlog")
    p.add_argument("--state-dir", default=None, help="persist parameters here")
    p.add_argument("--signing-key", default=None, help="key file: require signed commands")
    p.add_argument("--origin", default=None, metavar="LAT,LON,ALT",
                   help="home / position origin: degrees, degrees, ground metres AMSL")
    p.add_argument("--no-tcp", action="store_true", help="do not open the TCP server")
    p.add_argument("--duration-s", type=float, default=None, help="stop after this long")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        plan = LinkPlan.for_instance(args.instance, args.host, tcp=not args.no_tcp)
        key = load_key(args.signing_key) if args.signing_key else None
        origin = Origin(*(float(x) for x in args.origin.split(","))) if args.origin \
            else Origin()
    except (ValueError, TypeError, SigningKeyError) as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 2
    params = ParameterStore(StateStore(args.state_dir) if args.state_dir else None)
    if params.load_error:
        print(f"demo: parameters: {params.load_error}", file=sys.stderr)
    vehicle = ThreadSafeVehicle(FakeVehicle(params))
    config = EndpointConfig(system_id=plan.system_id, origin=origin, signing_key=key)
    server = MavlinkServer(vehicle, params, plan, tlog_path=args.tlog, config=config)
    try:
        server.start()
    except OSError as exc:
        print(f"demo: cannot open links: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    # Not stop.set in the handler: the loop below may be inside stop.wait (hfa_bus.stopping).
    StopSignals(exit_after_s=SERVICE_EXIT_AFTER_S, prog="demo").install().add(stop.set)
    print(f"MAVLink demo (fake vehicle) up, {server.describe()}", flush=True)
    deadline = None if args.duration_s is None else time.monotonic() + args.duration_s
    next_step = time.monotonic()
    while not stop.is_set():
        if deadline is not None and time.monotonic() >= deadline:
            break
        vehicle.step(STEP_S)
        next_step += STEP_S
        stop.wait(max(0.0, next_step - time.monotonic()))
    server.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
