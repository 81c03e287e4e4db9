"""A fleet in real time on this machine (issue 13): CPU per vehicle and vehicles held.

``python -m autopilot fleet --vehicles N`` (one router, N plants and N autopilots, real time,
100 Hz), idle flight at trim; a zenoh client of the router in this process records every
vehicle's ActuatorCommand arrival times. A vehicle is held in real time when its commands
come at >= 99 Hz with no gap over 50 ms and its plant's watchdog never tripped. CPU per
vehicle is the vehicle processes' own CPU time (/proc, user + system) over the window
divided by N; the router's is reported beside it. ``make bench`` measures one vehicle and
ten (30 s); the issue's figures are

    .venv/bin/python -m bench.bench_fleet --vehicles 10 --seconds 60 --learn
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from autopilot.fleet import vehicles
from bench.common import BenchRow
from hfa_bus import Keys, ZenohBus, ZenohConfig
from hfa_harness.system import Process, free_tcp_port, learn_over_mavlink, wait_for

FIRST_INSTANCE = 120
CLK_TCK = os.sysconf("SC_CLK_TCK")


def _descendants(pid: int) -> list[int]:
    kids: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
                kids.setdefault(ppid, []).append(int(entry))
            except (OSError, ValueError, IndexError):
                pass
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for c in kids.get(p, []):
            out.append(c)
            todo.append(c)
    return out


def _cmdline(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def _cpu_s(pids: list[int]) -> float:
    total = 0.0
    for p in pids:
        try:
            with open(f"/proc/{p}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / CLK_TCK
        except (OSError, ValueError, IndexError):
            pass
    return total


def _findings(fleet, times, lock, logs: Path, t0: float, t1: float, trips0: dict) -> list[dict]:
    out = []
    for v in fleet:
        with lock:
            t = np.array([x for x in times[v.name] if t0 <= x <= t1])
        gaps = np.diff(t) * 1e3 if len(t) > 1 else np.array([np.inf])
        trips = _trips(logs, v) - trips0.get(v.name, 0)
        rate = (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 else 0.0
        out.append({"vehicle": v.name, "rate_hz": rate, "worst_gap_ms": float(gaps.max()),
                    "trips": trips,
                    "held": rate >= 99.0 and gaps.max() <= 50.0 and trips == 0})
    return out


def _trips(logs: Path, v) -> int:
    try:
        return (logs / f"{v.name}-plant.log").read_text().count("holding trim")
    except OSError:
        return 0


def _learn(v, timeout_s: float = 300.0) -> tuple[int | None, float, float]:
    """One learning run on ``v`` over MAVLink (MAV_CMD_USER_1, the long-running learn):
    ``(final COMMAND_ACK result or None, start, end)`` in ``time.monotonic()``."""
    from pymavlink import mavutil

    m = mavutil.mavlink_connection(f"tcp:127.0.0.1:{v.tcp_port}", source_system=247)
    try:
        m.wait_heartbeat(timeout=30)
        return learn_over_mavlink(m, timeout_s)
    except RuntimeError:  # no run finished in time
        return None, time.monotonic(), time.monotonic()
    finally:
        m.close()


def _cost_gap(state_dir: Path) -> float:
    """The learned gain's relative cost gap against the Riccati answer at 5 deg."""
    import math

    from autopilot.learning.augmented import augment, relative_cost_gap
    from autopilot.parameters import ParameterStore
    from autopilot.service import load_learned_gain
    from autopilot.settings import control_settings
    from autopilot.state_store import StateStore
    from plant_sim.linearize import design_model

    s = control_settings(ParameterStore().values())
    K = load_learned_gain(StateStore(state_dir), 1, s.n_z())
    if K is None:
        return float("nan")
    system = augment(*design_model(math.radians(5.0)).control_model)
    return float(relative_cost_gap(system, K, np.diag(s.q_diag), np.diag(s.r_diag)))


def measure(n: int, seconds: float, learn: bool = False) -> dict:
    """A fleet of ``n`` flying idle for ``seconds``; with ``learn``, then a learning run on
    the first vehicle while the others fly. Returns cores per vehicle (idle window, router
    included), per-vehicle findings for the idle window and, with ``learn``, for the others
    during the run, the run's result and its cost gap."""
    port = free_tcp_port()
    fleet = vehicles(n, FIRST_INSTANCE)
    with tempfile.TemporaryDirectory() as tmp:
        proc = Process("fleet", ["-m", "autopilot", "fleet", "--vehicles", str(n),
                                 "--router-port", str(port), "--first-instance",
                                 str(FIRST_INSTANCE), "--state-dir", f"{tmp}/state"],
                       Path(tmp))
        bus = None
        subs = []
        try:
            wait_for(lambda: "Ctrl-C to stop." in proc.log(), 120, "the fleet")
            bus = ZenohBus.open(ZenohConfig(mode="client", connect=(f"tcp/127.0.0.1:{port}",)))
            times: dict[str, list[float]] = {v.name: [] for v in fleet}
            lock = threading.Lock()

            def on(name):
                def cb(_key, _payload):
                    t = time.monotonic()
                    with lock:
                        times[name].append(t)
                return cb

            subs = [bus.subscribe(Keys(v.name).actuator_cmd, on(v.name)) for v in fleet]
            wait_for(lambda: all(len(t) > 200 for t in times.values()), 120,
                     "every vehicle flying")
            logs = Path(tmp) / "state" / "logs"
            time.sleep(2.0)  # past the start-up transients
            trips0 = {v.name: _trips(logs, v) for v in fleet}
            pids = _descendants(proc.pid)
            router = [p for p in pids if "hfa_bus router" in _cmdline(p)]
            c0, r0, t0 = _cpu_s(pids), _cpu_s(router), time.monotonic()
            time.sleep(seconds)
            c1, r1, t1 = _cpu_s(pids), _cpu_s(router), time.monotonic()
            out = {"cores_per_vehicle": (c1 - c0) / (t1 - t0) / n,
                   "router_cores": (r1 - r0) / (t1 - t0),
                   "idle": _findings(fleet, times, lock, logs, t0, t1, trips0)}
            out["vehicle_cores"] = out["cores_per_vehicle"] - out["router_cores"] / n
            if learn:
                trips0 = {v.name: _trips(logs, v) for v in fleet}
                result, a, b = _learn(fleet[0])
                out["learn_result"] = result
                out["learn_s"] = b - a
                out["during"] = _findings(fleet[1:], times, lock, logs, a, b, trips0)
                out["gap"] = _cost_gap(Path(tmp) / "state" / fleet[0].name)
            return out
        finally:
            for s in subs:
                s.close()
            if bus is not None:
                bus.close()
            proc.stop()


def run() -> list[BenchRow]:
    one = measure(1, 20.0)
    ten = measure(10, 30.0)
    held = sum(r["held"] for r in ten["idle"])
    worst = max(r["worst_gap_ms"] for r in ten["idle"])
    return [
        BenchRow("CPU per idle vehicle, plant + autopilot (fleet of 10)",
                 ten["vehicle_cores"], "cores", "a fleet of 1", one["vehicle_cores"],
                 ten["vehicle_cores"] / one["vehicle_cores"], goal="<= 0.12 cores",
                 note=f"ratio = 10-fleet / 1-fleet; the router adds {ten['router_cores']:.3f} "
                      f"cores for the 10 ({ten['cores_per_vehicle']:.3f} per vehicle with it)"),
        BenchRow("vehicles held in real time (fleet of 10, 30 s)", float(held), "vehicles",
                 "a fleet of 1", float(sum(r["held"] for r in one["idle"])),
                 held / max(1, sum(r["held"] for r in one["idle"])), goal="10 of 10",
                 note=f">= 99 Hz, no gap > 50 ms, no watchdog trip; worst gap {worst:.1f} ms"),
    ]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.bench_fleet", description=__doc__)
    p.add_argument("--vehicles", type=int, default=10)
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--learn", action="store_true",
                   help="then a learning run on the first vehicle while the others fly")
    a = p.parse_args(argv)
    out = measure(a.vehicles, a.seconds, a.learn)

    def show(rows, what):
        for r in rows:
            print(f"{r['vehicle']:<6} {r['rate_hz']:6.1f} Hz  worst gap "
                  f"{r['worst_gap_ms']:6.1f} ms  trips {r['trips']}  "
                  f"{'held' if r['held'] else 'NOT held'}")
        print(f"{sum(r['held'] for r in rows)}/{len(rows)} vehicles held in real time {what}")

    show(out["idle"], f"over {a.seconds:.0f} s idle")
    print(f"{out['vehicle_cores']:.3f} cores per vehicle (plant + autopilot + solver "
          f"process); the router {out['router_cores']:.3f} cores for all "
          f"({out['cores_per_vehicle']:.3f} per vehicle with its share)")
    if a.learn:
        show(out["during"], f"during the learning run on vfa1 ({out['learn_s']:.0f} s)")
        print(f"vfa1 learning: final ack {out['learn_result']} (0 = ACCEPTED), cost gap "
              f"{out['gap']:.2e} against the Riccati answer at 5 deg")
    held = all(r["held"] for r in out["idle"] + out.get("during", []))
    return 0 if held and (not a.learn or out["learn_result"] == 0) else 1


if __name__ == "__main__":
    sys.exit(main())
