"""``python -m hfa_bus.hil {record,replay,device}``: the HIL stubs on zenoh.

- ``record --vehicle X --seconds S --out F``: record what the plant of X publishes.
- ``replay --in F --vehicle X [--record-commands OUT] [--speed K] [--lockstep]
  [--wait-for ROLE]``:
  stand in for the plant of X with the recorded data; save the commands received.
- ``device --vehicle X [--sensor-hz HZ]``: the device template with its stand-in
  hardware (``LagDevice``), until SIGINT/SIGTERM or ``--seconds``.

Zenoh endpoints: ``--mode/--connect/--listen``, else ``HFA_ZENOH_MODE``,
``HFA_ZENOH_CONNECT``, ``HFA_ZENOH_LISTEN``. Bad arguments or an unreadable
recording: one line and exit 2; a bus that does not open: exit 1.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
from pathlib import Path

from hfa_bus.stopping import SERVICE_EXIT_AFTER_S, StopSignals
from hfa_bus.zenoh_bus import BusOpenError, ZenohConfig, open_with_retry

PROG = "python -m hfa_bus.hil"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record", help="record what the plant publishes")
    rec.add_argument("--seconds", type=float, required=True)
    rec.add_argument("--out", type=Path, required=True)
    rep = sub.add_parser("replay", help="publish a recording in place of the plant")
    rep.add_argument("--in", dest="input", type=Path, required=True)
    rep.add_argument("--record-commands", type=Path, default=None)
    rep.add_argument("--speed", type=float, default=1.0, help="real time: wall-time scale")
    rep.add_argument("--wait-for", metavar="ROLE", default=None,
                     help="start once the liveliness token alive/ROLE is seen (e.g. autopilot)")
    rep.add_argument("--lockstep", action="store_true",
                     help="wait for the command answering each Sensors (ignore wall times)")
    dev = sub.add_parser("device", help="run the device template with stand-in hardware")
    dev.add_argument("--sensor-hz", type=float, default=float(os.environ.get("HFA_SENSOR_HZ",
                                                                              "100")))
    dev.add_argument("--seconds", type=float, default=None, help="stop after this long")
    for s in (rec, rep, dev):
        s.add_argument("--vehicle", default=os.environ.get("HFA_VEHICLE", "vfa1"))
        s.add_argument("--mode", default=None, help="zenoh mode: peer, client or router")
        s.add_argument("--connect", default=None, help="comma-separated zenoh endpoints")
        s.add_argument("--listen", default=None, help="comma-separated zenoh endpoints")
    return p


def _zenoh_config(args: argparse.Namespace) -> ZenohConfig:
    env = ZenohConfig.from_env()

    def eps(text: str | None, default: tuple[str, ...]) -> tuple[str, ...]:
        return default if text is None else tuple(e.strip() for e in text.split(",") if e.strip())

    return ZenohConfig(mode=args.mode or env.mode, connect=eps(args.connect, env.connect),
                       listen=eps(args.listen, env.listen))


def _record(args, bus, keys, stops) -> int:
    from hfa_bus.hil.recorder import record

    stop = threading.Event()
    stops.add(stop.set)
    print(f"recording the plant of {keys.vehicle} for {args.seconds:g} s to {args.out}",
          flush=True)
    counts = record(bus, keys, args.seconds, args.out, stop=stop)
    print(f"recorded {', '.join(f'{n} {k}' for k, n in counts.items())} to {args.out}",
          flush=True)
    return 0 if counts.get("Sensors") else 1


def _replay(args, bus, keys, records, stops) -> int:
    from hfa_bus.hil.recording import write_recording
    from hfa_bus.hil.replay import ReplayStub

    stub = ReplayStub(bus, keys, records, speed=args.speed, lockstep=args.lockstep)
    stops.add(stub.stop)
    try:
        if args.wait_for is not None:
            print(f"waiting for {keys.alive(args.wait_for)}", flush=True)
            if not stub.wait_for_peer(args.wait_for, timeout_s=120.0):
                print(f"{PROG} replay: {args.wait_for} did not appear in 120 s", file=sys.stderr)
                return 1
        print(f"replaying {len(stub.plan)} records as the plant of {keys.vehicle}", flush=True)
        result = stub.run()
    finally:
        stub.close()
    if args.record_commands is not None:
        with open(args.record_commands, "wb") as f:
            write_recording(f, list(stub.commands))
    print(f"published {result.published} ({result.sensors_published} Sensors), received "
          f"{result.commands} commands ({result.commands_dropped} rejected)"
          + (f", {result.answered} Sensors answered in time" if args.lockstep else ""),
          flush=True)
    return 0


def _device(args, bus, stops) -> int:
    from hfa_bus.hil.device_template import BridgeConfig, DeviceBridge, LagDevice

    config = BridgeConfig(vehicle=args.vehicle, sensor_hz=args.sensor_hz)
    bridge = DeviceBridge(bus, config, LagDevice(dt_s=1.0 / config.sensor_hz))
    stops.add(bridge.stop)
    if args.seconds is not None:
        timer = threading.Timer(args.seconds, bridge.stop)
        timer.daemon = True
        timer.start()
    print(f"device template on {args.vehicle} at {config.sensor_hz:g} Hz", flush=True)
    try:
        bridge.run()
    finally:
        bridge.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    from hfa_bus.hil.recording import RecordingError, load_recording
    from hfa_bus.keys import InvalidVehicleName, Keys

    records = None
    try:
        keys = Keys(args.vehicle)
        config = _zenoh_config(args)
        if args.command == "record" and not 0 < args.seconds <= 86_400:
            raise ValueError(f"--seconds must be in (0, 86400], got {args.seconds}")
        if args.command == "replay":
            if args.wait_for is not None:
                keys.alive(args.wait_for)
            records = load_recording(args.input)
            if not (args.speed > 0):
                raise ValueError(f"--speed must be positive, got {args.speed}")
        if args.command == "device" and not 0 < args.sensor_hz <= 10_000:
            raise ValueError(f"--sensor-hz must be in (0, 10000], got {args.sensor_hz}")
    except (ValueError, InvalidVehicleName, RecordingError, OSError) as exc:
        print(f"{PROG} {args.command}: error: {exc}", file=sys.stderr)
        return 2
    # The handlers only note the signal; a watcher thread calls the stop (see
    # hfa_bus.stopping). Installed before the bus opens (it may wait for a router) and left
    # in place to the exit. No forced exit for the recorder: it saves after the stop, and a
    # long recording is worth the wait.
    stops = StopSignals(exit_after_s=None if args.command == "record" else SERVICE_EXIT_AFTER_S,
                        prog=f"{PROG} {args.command}").install()
    try:
        bus = open_with_retry(config, timeout_s=30.0, should_stop=lambda: stops.requested)
    except BusOpenError as exc:
        print(f"{PROG} {args.command}: {exc}", file=sys.stderr)
        return 1
    try:
        if args.command == "record":
            return _record(args, bus, keys, stops)
        if args.command == "replay":
            return _replay(args, bus, keys, records, stops)
        return _device(args, bus, stops)
    finally:
        bus.close()


if __name__ == "__main__":
    from hfa_bus.stopping import exit_process

    exit_process(main())  # without Python's module teardown: a bounded stop (see there)
