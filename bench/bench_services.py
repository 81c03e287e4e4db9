"""Plant and autopilot over zenoh: lockstep speed and real-time latency (issue 4).

- Lockstep: the plant service runs here, the autopilot as its own process
  (``python -m autopilot run --no-mavlink``); real-time factor = simulated
  time / wall time over a fixed number of 100 Hz steps. Same-run baseline: the
  identical closed loop (the same services) in one process over the in-memory
  bus, which is what the loop costs without any transport.
- Real time: the plant at 100 Hz; a local subscriber on the plant's session
  sees each ``Sensors`` as it is published and each ``ActuatorCommand`` as it
  arrives; latency = command arrival - sensor publication, paired by step.
  Baseline: a raw TCP round trip on loopback, measured in the same run.
"""

from __future__ import annotations

import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from bench.common import BenchRow
from hfa_bus import (
    ActuatorCommand,
    Keys,
    MemoryNetwork,
    Sensors,
    SyncMode,
    ZenohBus,
    ZenohConfig,
    subscribe_messages,
)
from plant_sim.core import PlantConfig
from plant_sim.service import PlantService

REPO = Path(__file__).resolve().parents[1]
LOCKSTEP_STEPS = 3000  # 30 s of simulated time at 100 Hz
LOCKSTEP_SEGMENTS = 5  # the figure is their median
REALTIME_S = 10.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_autopilot(endpoint: str, state_dir: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "autopilot", "run", "--connect", endpoint, "--no-mavlink",
         "--state-dir", state_dir], cwd=REPO, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL, env=dict(os.environ, PYTHONUNBUFFERED="1"))


def _wait_autopilot(bus, keys: Keys, timeout_s: float = 30.0) -> None:
    alive = threading.Event()
    handle = bus.watch_liveliness(keys.alive_autopilot, lambda _k, up: up and alive.set())
    try:
        if not alive.wait(timeout_s):
            raise RuntimeError("the autopilot did not come up")
    finally:
        handle.close()


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def lockstep_rtf_zenoh(segments: int = LOCKSTEP_SEGMENTS) -> list[float]:
    """Real-time factors of ``segments`` runs of LOCKSTEP_STEPS steps (one autopilot process,
    one plant, after a warm-up): a shared 2-core machine moves single runs by +-10 %."""
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    keys = Keys("vfa1")
    factors = []
    with tempfile.TemporaryDirectory() as state, ZenohBus.open(
            ZenohConfig(listen=(endpoint,))) as bus:
        proc = _start_autopilot(endpoint, state)
        try:
            _wait_autopilot(bus, keys)
            plant = PlantService(bus, PlantConfig(sync=SyncMode.LOCKSTEP))
            plant.run(max_steps=200)  # warm-up: JIT, first commands, discovery
            for _ in range(segments):
                t0 = time.perf_counter()
                plant.run(max_steps=LOCKSTEP_STEPS)
                factors.append(LOCKSTEP_STEPS * 0.01 / (time.perf_counter() - t0))
            timeouts = plant.core.command_timeouts
            plant.close()
        finally:
            _stop(proc)
    if timeouts:
        raise RuntimeError(f"{timeouts} lockstep timeouts: the measurement is not valid")
    return factors


def lockstep_rtf_memory() -> float:
    from autopilot.app import build_autopilot

    net = MemoryNetwork()
    with tempfile.TemporaryDirectory() as state:
        app = build_autopilot(net.bus(), "vfa1", state)
        worker = threading.Thread(target=app.service.run, daemon=True)
        worker.start()
        plant = PlantService(net.bus(), PlantConfig(sync=SyncMode.LOCKSTEP))
        plant.run(max_steps=200)
        t0 = time.perf_counter()
        plant.run(max_steps=LOCKSTEP_STEPS)
        wall = time.perf_counter() - t0
        app.service.stop()
        worker.join(timeout=5)
        app.close()
    return LOCKSTEP_STEPS * 0.01 / wall


def realtime_latency_ms() -> tuple[float, float, int]:
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    keys = Keys("vfa1")
    published: dict[int, float] = {}
    latencies: list[float] = []

    def on_sensors(m: Sensors) -> None:
        published[m.step] = time.perf_counter()

    def on_command(m: ActuatorCommand) -> None:
        t = published.pop(m.step, None)
        if t is not None:
            latencies.append((time.perf_counter() - t) * 1e3)

    with tempfile.TemporaryDirectory() as state, ZenohBus.open(
            ZenohConfig(listen=(endpoint,))) as bus:
        proc = _start_autopilot(endpoint, state)
        try:
            _wait_autopilot(bus, keys)
            subs = [subscribe_messages(bus, keys.sensors, Sensors, on_sensors),
                    subscribe_messages(bus, keys.actuator_cmd, ActuatorCommand, on_command)]
            plant = PlantService(bus, PlantConfig(sync=SyncMode.REALTIME))
            plant.run(max_steps=100)
            latencies.clear()
            plant.run(max_steps=round(REALTIME_S / 0.01))
            plant.close()
            for s in subs:
                s.close()
        finally:
            _stop(proc)
    q = statistics.quantiles(latencies, n=100)
    return q[49], q[98], len(latencies)


def tcp_round_trip_ms(n: int = 1000) -> float:
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)

    def echo() -> None:
        conn, _ = srv.accept()
        with conn:
            while data := conn.recv(256):
                conn.sendall(data)

    threading.Thread(target=echo, daemon=True).start()
    cli = socket.create_connection(srv.getsockname())
    cli.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        cli.sendall(b"x" * 224)
        got = 0
        while got < 224:
            got += len(cli.recv(256))
        times.append((time.perf_counter() - t0) * 1e3)
    cli.close()
    srv.close()
    return statistics.median(times)


def run() -> list[BenchRow]:
    sys.setswitchinterval(0.0005)  # as the service entry points do (the plant runs here)
    rtf_mem = lockstep_rtf_memory()
    segments = lockstep_rtf_zenoh()
    rtf_z = statistics.median(segments)
    p50, p99, n = realtime_latency_ms()
    tcp = tcp_round_trip_ms()
    return [
        BenchRow("lockstep closed loop over zenoh, 100 Hz", rtf_z, "x RT",
                 "same loop, in-memory bus", rtf_mem, rtf_z / rtf_mem,
                 goal=">= 20x real time",
                 note=f"median of {len(segments)} runs of {LOCKSTEP_STEPS} steps (min "
                      f"{min(segments):.1f}, max {max(segments):.1f}); ratio = zenoh / "
                      "in-memory (transport cost)"),
        BenchRow("real-time sensor->command latency p50", p50, "ms", "raw TCP round trip",
                 tcp, p50 / tcp, goal="<= 1 ms", note=f"{n} steps; ratio = latency / TCP"),
        BenchRow("real-time sensor->command latency p99", p99, "ms", "raw TCP round trip",
                 tcp, p99 / tcp, goal="<= 5 ms"),
    ]


