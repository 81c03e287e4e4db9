"""``python -m hfa_bus check``: the conformance checker's command line (thin edge).

Zenoh endpoints come from ``--mode/--connect/--listen``, else from ``HFA_ZENOH_MODE``,
``HFA_ZENOH_CONNECT`` and ``HFA_ZENOH_LISTEN``; with none at all the checker joins as
a peer connecting to ``tcp/127.0.0.1:7447`` (the default router endpoint).
Exit status: 0 the device conforms, 1 it does not (or the bus would not open),
2 bad arguments.
"""

from __future__ import annotations

import argparse
import os
import sys

from hfa_bus.zenoh_bus import DEFAULT_ENDPOINT


def add_check_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--vehicle", default=os.environ.get("HFA_VEHICLE", "vfa1"))
    p.add_argument("--seconds", type=float, default=5.0, help="how long to watch (wall s)")
    p.add_argument("--role", default="plant", help="liveliness role of the device (plant)")
    p.add_argument("--expect-hz", type=float, default=None,
                   help="expected wall sensor rate (default: announced in PlantStatus)")
    p.add_argument("--rate-tolerance", type=float, default=0.10, help="relative, e.g. 0.1")
    p.add_argument("--max-jitter-ms", type=float, default=30.0, help="allowed p99 jitter")
    p.add_argument("--max-gap-fraction", type=float, default=0.02)
    p.add_argument("--min-samples", type=int, default=10)
    p.add_argument("--mode", default=None, help="zenoh mode: peer, client or router")
    p.add_argument("--connect", default=None, help="comma-separated zenoh endpoints")
    p.add_argument("--listen", default=None, help="comma-separated zenoh endpoints")


def _endpoints(text: str | None) -> tuple[str, ...] | None:
    if text is None:
        return None
    return tuple(e.strip() for e in text.split(",") if e.strip())


def run_check(args: argparse.Namespace) -> int:
    from hfa_bus.conformance import CheckLimits, watch
    from hfa_bus.keys import InvalidVehicleName, Keys
    from hfa_bus.zenoh_bus import BusOpenError, ZenohConfig, open_with_retry

    try:
        if not (0 < args.seconds <= 3600):
            raise ValueError(f"--seconds must be in (0, 3600], got {args.seconds}")
        keys = Keys(args.vehicle)
        keys.alive(args.role)
        limits = CheckLimits(rate_tolerance=args.rate_tolerance,
                             max_jitter_s=args.max_jitter_ms / 1e3,
                             max_gap_fraction=args.max_gap_fraction,
                             min_samples=args.min_samples, expect_hz=args.expect_hz)
        env = ZenohConfig.from_env()
        connect = _endpoints(args.connect)
        listen = _endpoints(args.listen)
        connect = env.connect if connect is None else connect
        listen = env.listen if listen is None else listen
        if not connect and not listen:
            connect = (DEFAULT_ENDPOINT,)
        config = ZenohConfig(mode=args.mode or env.mode, connect=connect, listen=listen)
    except (ValueError, InvalidVehicleName) as exc:
        print(f"python -m hfa_bus check: error: {exc}", file=sys.stderr)
        return 2
    try:
        bus = open_with_retry(config, timeout_s=10.0)
    except BusOpenError as exc:
        print(f"python -m hfa_bus check: {exc}", file=sys.stderr)
        return 1
    print(f"watching vehicle {keys.vehicle} for {args.seconds:g} s "
          f"({config.mode}, connect={','.join(config.connect) or '-'})", flush=True)
    try:
        report = watch(bus, keys, args.seconds, limits, role=args.role)
    finally:
        bus.close()
    print(report.text(), flush=True)
    return 0 if report.passed else 1
