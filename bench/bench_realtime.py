"""The control loop's period while learning, in the real-time emulator (issue 12).

The plant and the autopilot as the processes ``make run`` starts (``plant_sim run`` in real
time at 100 Hz, ``autopilot run`` with its MAVLink links; here each with a zenoh listener,
so that an observer can reach both: zenoh peers do not forward for third parties), and a
zenoh observer of ``actuator_cmd`` in this process: the gaps
between consecutive commands while idle, then during learning runs started over MAVLink,
and the plant's watchdog trips (its log says "holding trim"). ``make bench`` runs a short
version (two Algorithm 1 runs); the issue's measurement is

    .venv/bin/python -m bench.bench_realtime --runs 10 --algorithm 1
    .venv/bin/python -m bench.bench_realtime --runs 3 --algorithm 2
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from pymavlink import mavutil

from bench.common import BenchRow
from hfa_bus import Keys, ZenohBus, ZenohConfig
from hfa_harness.system import Services, learn_over_mavlink, wait_for

INSTANCE = 110  # MAVLink instance (ports apart from the tests' and the report's)
IDLE_S = 30.0


class CommandClock:
    """Arrival times of every ActuatorCommand on the bus (a zenoh peer of its own)."""

    def __init__(self, endpoints: tuple[str, ...], vehicle: str = "vfa1") -> None:
        self.bus = ZenohBus.open(ZenohConfig(connect=tuple(endpoints)))
        self.times: list[float] = []
        self._lock = threading.Lock()
        self._sub = self.bus.subscribe(Keys(vehicle).actuator_cmd, self._on)

    def _on(self, _key, _payload) -> None:
        t = time.monotonic()
        with self._lock:
            self.times.append(t)

    def between(self, t0: float, t1: float) -> np.ndarray:
        with self._lock:
            t = np.array([x for x in self.times if t0 <= x <= t1])
        return np.diff(t) * 1e3 if len(t) > 1 else np.array([])

    def close(self) -> None:
        self._sub.close()
        self.bus.close()


def measure(runs: int = 2, algorithm: int = 1, idle_s: float = IDLE_S, verbose=False):
    """``(idle gaps ms, learning gaps ms, applied runs, watchdog trips)``."""
    with tempfile.TemporaryDirectory() as tmp:
        svc = Services(Path(tmp), Path(tmp) / "state", INSTANCE,
                       plant_args=("--sync", "realtime", "--measurement",
                                   "full" if algorithm == 1 else "output"),
                       autopilot_args=("--algorithm", str(algorithm)))
        clock = m = None
        try:
            svc.start_plant()
            svc.start_autopilot()
            wait_for(lambda: "tcp   listening" in svc.autopilot.log(), 60, "the autopilot")
            clock = CommandClock(svc.endpoints)
            m = mavutil.mavlink_connection(f"tcp:127.0.0.1:{5760 + 10 * INSTANCE}",
                                           source_system=249)
            m.wait_heartbeat(timeout=15)
            wait_for(lambda: len(clock.times) > 100, 30, "commands on the bus")
            t0 = time.monotonic()
            time.sleep(idle_s)
            idle = clock.between(t0, time.monotonic())
            learning, applied = [], 0
            for k in range(runs):
                result, start, end = learn_over_mavlink(m, timeout_s=600)
                applied += result == mavutil.mavlink.MAV_RESULT_ACCEPTED
                gaps = clock.between(start, end + 1.0)  # and the hand-off after it
                learning.append(gaps)
                if verbose:
                    print(f"run {k}: {'applied' if result == 0 else result}, "
                          f"{len(gaps)} commands, worst gap {gaps.max():.1f} ms", flush=True)
            trips = svc.plant.log().count("holding trim")
            return idle, np.concatenate(learning), applied, trips
        finally:
            if m is not None:
                m.close()
            if clock is not None:
                clock.close()
            svc.stop()


def run() -> list[BenchRow]:
    idle, learning, applied, trips = measure(runs=2)
    note = (f"{len(learning)} commands over 2 Algorithm 1 runs ({applied} applied), "
            f"{trips} plant watchdog trips; idle: {len(idle)} commands over {IDLE_S:.0f} s")
    return [
        BenchRow("real-time command gap while learning, worst", float(learning.max()), "ms",
                 "the same, idle", float(idle.max()), float(learning.max() / idle.max()),
                 goal="<= 30 ms, no watchdog trip", note=note),
        BenchRow("real-time command gap while learning, p99",
                 float(np.percentile(learning, 99)), "ms", "the same, idle",
                 float(np.percentile(idle, 99)),
                 float(np.percentile(learning, 99) / np.percentile(idle, 99)),
                 note="ratio = learning / idle"),
    ]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.bench_realtime", description=__doc__)
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--algorithm", type=int, choices=(1, 2), default=1)
    p.add_argument("--idle", type=float, default=IDLE_S, help="idle seconds first")
    a = p.parse_args(argv)
    idle, learning, applied, trips = measure(a.runs, a.algorithm, a.idle, verbose=True)
    print(f"idle: {len(idle)} commands, worst gap {idle.max():.1f} ms, p99 "
          f"{np.percentile(idle, 99):.1f} ms")
    print(f"learning (Algorithm {a.algorithm}, {a.runs} runs, {applied} applied): "
          f"{len(learning)} commands, worst gap {learning.max():.1f} ms, p99 "
          f"{np.percentile(learning, 99):.1f} ms, gaps over 30 ms: "
          f"{int(np.sum(learning > 30))}; plant watchdog trips: {trips}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
