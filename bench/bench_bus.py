"""Bus benchmarks: codec cost per Sensors message, zenoh round trip vs raw TCP.

1. ``encode + decode`` of one ``Sensors`` message with :mod:`hfa_bus.codec`,
   against two naive baselines in the same run: JSON of the field dict, and a
   dict-driven ``struct.pack`` / ``unpack`` of each field in turn.
2. Round trip between two processes on loopback (this one and an echo child
   that decodes ``Sensors`` and answers an ``ActuatorCommand``): zenoh peer to
   peer (real-time delivery) at 100 Hz, p50 and p99, and back-to-back in
   lockstep delivery; the same exchange over a raw TCP socket (TCP_NODELAY)
   with the same codec work on both sides is the baseline.

``python -m bench bus`` runs it. ``python -m bench.bench_bus --echo-zenoh EP`` /
``--echo-tcp PORT`` are the child modes (used internally).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

from bench.common import BenchRow, median_time_s
from hfa_bus import (
    FULL_STATE_VALID,
    ActuatorCommand,
    Delivery,
    Keys,
    MeasurementMode,
    MessageQueue,
    Sensors,
    ZenohBus,
    ZenohConfig,
    decode,
    encode,
    open_with_retry,
    publish_message,
    subscribe_messages,
)
from hfa_bus.messages import spec

REPO = Path(__file__).resolve().parents[1]
KEYS = Keys("bench")
RATE_HZ = 100.0
N_PACED = 300          # 3 s at 100 Hz per transport
N_BACK_TO_BACK = 1000
SENSORS_SIZE = spec(Sensors).size
COMMAND_SIZE = spec(ActuatorCommand).size


def sample_sensors(step: int = 12345) -> Sensors:
    values = {f.name: 0.1 * i + 1e-3 for i, f in enumerate(spec(Sensors).body) if f.is_float}
    return Sensors(step=step, time_ns=step * 10_000_000,
                   measurement_mode=MeasurementMode.FULL_STATE, valid_mask=FULL_STATE_VALID,
                   **values)


def answer(msg: Sensors) -> ActuatorCommand:
    return ActuatorCommand(step=msg.step, time_ns=msg.time_ns, thrust_n=msg.thrust_n,
                           delta_ac_rad=0.0, delta_ao_rad=msg.delta_ao_rad,
                           delta_ec_rad=msg.delta_ec_rad, delta_eo_rad=msg.delta_eo_rad)


# -- 1. codec -----------------------------------------------------------------

def _json_round_trip(msg: Sensors) -> Sensors:
    d = {f.name: getattr(msg, f.name) for f in spec(Sensors).fields}
    back = json.loads(json.dumps(d))
    return Sensors(**back)


_NAIVE_FIELDS = [(f.name, "<" + f.struct_char) for f in spec(Sensors).fields]


def _naive_struct_round_trip(msg: Sensors) -> Sensors:
    parts = [struct.pack(fmt, getattr(msg, name)) for name, fmt in _NAIVE_FIELDS]
    data = b"".join(parts)
    values, offset = {}, 0
    for name, fmt in _NAIVE_FIELDS:
        (values[name],) = struct.unpack_from(fmt, data, offset)
        offset += struct.calcsize(fmt)
    return Sensors(**values)


def codec_rows() -> list[BenchRow]:
    msg = sample_sensors()
    n = 2000

    def per_call(fn) -> float:
        return median_time_s(lambda: [fn(msg) for _ in range(n)], repeats=7) / n * 1e6

    ours = per_call(lambda m: decode(encode(m)))
    as_json = per_call(_json_round_trip)
    naive = per_call(_naive_struct_round_trip)
    return [
        BenchRow("bus codec encode+decode Sensors", ours, "us", "json dict", as_json,
                 as_json / ours, note=f"{SENSORS_SIZE} B fixed layout"),
        BenchRow("bus codec encode+decode Sensors (vs naive)", ours, "us",
                 "per-field struct", naive, naive / ours),
    ]


# -- 2. round trips -------------------------------------------------------------

def _child(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.Popen([sys.executable, "-m", "bench.bench_bus", *args], cwd=REPO, env=env,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()  # by PID: only our own child
    proc.wait(timeout=10)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _percentile(xs: list[float], p: float) -> float:
    xs = sorted(xs)
    k = (len(xs) - 1) * p
    lo, hi = math.floor(k), math.ceil(k)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def _paced(round_trip, n: int) -> list[float]:
    """Round-trip times (s) of ``n`` exchanges started on a 100 Hz wall-clock grid."""
    period = 1.0 / RATE_HZ
    out = []
    t_next = time.perf_counter()
    for step in range(n):
        t_next += period
        out.append(round_trip(step))
        delay = t_next - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
    return out


def _zenoh_round_trips(delivery: Delivery, paced: bool) -> list[float]:
    """Round-trip times (s) over zenoh with ``delivery`` on both sides (lost ones left out)."""
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    bus = ZenohBus.open(ZenohConfig(listen=(endpoint,)), delivery=delivery)
    child = _child(["--echo-zenoh", endpoint, "--delivery", delivery.value])
    try:
        assert child.stdout.readline().strip() == "ready"
        with MessageQueue(bus, KEYS.actuator_cmd, ActuatorCommand) as q:
            def round_trip(step: int) -> float:
                t0 = time.perf_counter()
                publish_message(bus, KEYS, sample_sensors(step))
                while True:
                    cmd = q.get(timeout=2.0)
                    if cmd is None:
                        return math.nan  # lost (real-time delivery may drop)
                    if cmd.step == step:
                        return time.perf_counter() - t0

            # the child's subscription reaches us asynchronously: wait for a first answer
            deadline = time.monotonic() + 10.0
            while math.isnan(round_trip(10**9)) and time.monotonic() < deadline:
                pass
            if paced:
                times = _paced(round_trip, N_PACED)
            else:
                times = [round_trip(step) for step in range(N_BACK_TO_BACK)]
        return [x for x in times if not math.isnan(x)]
    finally:
        _stop(child)
        bus.close()


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("peer closed")
        buf += chunk
    return bytes(buf)


def _tcp_round_trips() -> tuple[list[float], float]:
    port = _free_port()
    child = _child(["--echo-tcp", str(port)])
    try:
        assert child.stdout.readline().strip() == "ready"
        sock = socket.create_connection(("127.0.0.1", port), timeout=5.0)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        with sock:
            def round_trip(step: int) -> float:
                t0 = time.perf_counter()
                sock.sendall(encode(sample_sensors(step)))
                cmd = decode(_recv_exact(sock, COMMAND_SIZE), ActuatorCommand)
                assert cmd.step == step
                return time.perf_counter() - t0

            paced = _paced(round_trip, N_PACED)
            t0 = time.perf_counter()
            for step in range(N_BACK_TO_BACK):
                round_trip(step)
            rate = N_BACK_TO_BACK / (time.perf_counter() - t0)
        return paced, rate
    finally:
        _stop(child)


def latency_rows() -> list[BenchRow]:
    previous = sys.getswitchinterval()
    sys.setswitchinterval(0.0005)  # zenoh-notes: GIL hand-over otherwise delays callbacks
    try:
        z = _zenoh_round_trips(Delivery.REALTIME, paced=True)
        z_b2b = _zenoh_round_trips(Delivery.LOCKSTEP, paced=False)
        t, t_rate = _tcp_round_trips()
    finally:
        sys.setswitchinterval(previous)
    lost = N_PACED - len(z)
    z_rate = 1.0 / (sum(z_b2b) / len(z_b2b))
    rows = []
    for label, p, goal in (("p50", 0.5, "<= 1 ms (issue 4)"), ("p99", 0.99, "<= 5 ms (issue 4)")):
        zf, tf = _percentile(z, p) * 1e6, _percentile(t, p) * 1e6
        rows.append(BenchRow(f"zenoh p2p round trip {label} @100 Hz", zf, "us",
                             f"raw TCP {label}", tf, tf / zf, goal=goal,
                             note=f"{len(z)} samples, {lost} lost" if label == "p50" else ""))
    rows.append(BenchRow("zenoh lockstep round trips back-to-back", z_rate, "1/s",
                         "raw TCP", t_rate, z_rate / t_rate, goal=">= 2000/s (20x at 100 Hz)",
                         note="ratio = figure/baseline (rates)"))
    return rows


def run() -> list[BenchRow]:
    return codec_rows() + latency_rows()


# -- child modes ------------------------------------------------------------------

def _echo_zenoh(endpoint: str, delivery: Delivery) -> None:
    bus = open_with_retry(ZenohConfig(connect=(endpoint,)), 10.0, delivery=delivery)
    subscribe_messages(bus, KEYS.sensors, Sensors,
                       lambda m: publish_message(bus, KEYS, answer(m)))
    print("ready", flush=True)
    sys.stdin.read()  # until the parent goes away
    bus.close()


def _echo_tcp(port: int) -> None:
    with socket.create_server(("127.0.0.1", port)) as server:
        print("ready", flush=True)
        conn, _ = server.accept()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        with conn:
            try:
                while True:
                    msg = decode(_recv_exact(conn, SENSORS_SIZE), Sensors)
                    conn.sendall(encode(answer(msg)))
            except ConnectionError:
                return


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.bench_bus")
    p.add_argument("--echo-zenoh", metavar="ENDPOINT")
    p.add_argument("--delivery", choices=[d.value for d in Delivery], default="realtime")
    p.add_argument("--echo-tcp", metavar="PORT", type=int)
    args = p.parse_args(argv)
    sys.setswitchinterval(0.0005)
    guard = threading.Timer(120.0, lambda: os._exit(3))  # a child never outlives a stuck run
    guard.daemon = True
    guard.start()
    if args.echo_zenoh:
        _echo_zenoh(args.echo_zenoh, Delivery(args.delivery))
    elif args.echo_tcp:
        _echo_tcp(args.echo_tcp)
    else:
        from bench.common import format_table

        print(format_table(run()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
