"""Soak (issue 12): one simulated hour in lockstep through the services (``make soak``).

Plant (lockstep, nonlinear, 5 deg) and autopilot as processes, over zenoh and MAVLink as a
user runs them. Every simulated minute the speed setpoint changes (alternating 21.3 and
22.0 m/s, over MAVLink DO_CHANGE_SPEED); every tenth minute a learning run from the gain in
use instead, on the minute marks of simulated time (MAV_CMD_USER_1, retried while the
vehicle is not steady: after a setpoint change that takes about 5.5 simulated minutes,
and the minute marks a run overlaps are skipped). Until the plant has flown
360,000 steps (3600 s) it records:

- the resident memory (VmRSS) of the plant, the autopilot and the autopilot's solver
  process, each simulated minute; the growth counted from the end of the warm-up (the
  first learning run, which loads the solver's code and buffers) to the end;
- every ``Sensors`` step seen on the bus: a step that is not the previous one + 1 is lost
  (a jump) or duplicated (a repeat), and the plant's own counters of late commands and
  lockstep timeouts;
- the size of the state directory after each minute.

It prints the figures and exits 1 when a bar is missed: memory growth <= 5 MB per process,
no lost or duplicated step, no lockstep timeout, every learning run applied or rejected
with a reason, the state directory no larger at the end than after the first learning run
plus 1 MB.

    make soak                                  # = .venv/bin/python -m bench.soak
    .venv/bin/python -m bench.soak --sim-s 600 # a shorter one
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink import mavutil

from hfa_bus import Keys, PlantStatus, ZenohBus, ZenohConfig
from hfa_bus.channel import subscribe_messages
from hfa_bus.codec import decode_header
from hfa_harness.campaigns import learn
from hfa_harness.system import Gcs, Services, wait_for

INSTANCE = 112  # MAVLink instance (ports apart from the tests', the report's and the bench's)
SETPOINTS_M_S = (21.3, 22.0)
MINUTE_S = 60.0
LEARN_EVERY_MIN = 10
RSS_GROWTH_BAR_MB = 5.0
STATE_GROWTH_BAR_MB = 1.0


@dataclass
class StepWatch:
    """Continuity of the ``Sensors`` step counter as seen on the bus."""

    last: int | None = None
    seen: int = 0
    lost: int = 0
    duplicated: int = 0
    sim_s: float = 0.0
    lock: threading.Lock = field(default_factory=threading.Lock)

    def on_sample(self, _key: str, payload: bytes) -> None:
        h = decode_header(payload)
        with self.lock:
            if self.last is not None:
                if h.step <= self.last:
                    self.duplicated += 1
                elif h.step > self.last + 1:
                    self.lost += h.step - self.last - 1
            self.last = max(h.step, self.last if self.last is not None else h.step)
            self.seen += 1
            self.sim_s = h.time_ns * 1e-9


def _rss_mb(pid: int) -> float:
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def _children(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return [int(c) for c in f.read().split()]
    except OSError:
        return []


def _dir_mb(path: Path) -> float:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) / 1e6


def soak(sim_s: float, log_dir: Path, state_dir: Path, verbose: bool = True) -> dict:
    svc = Services(log_dir, state_dir, INSTANCE, plant_args=("--sync", "lockstep"))
    bus = gcs = None
    subs = []
    try:
        svc.start_plant()
        svc.start_autopilot()
        bus = ZenohBus.open(ZenohConfig(connect=svc.endpoints))
        keys = Keys("vfa1")
        steps = StepWatch()
        plant_status: list[PlantStatus] = []
        subs = [bus.subscribe(keys.sensors, steps.on_sample),
                subscribe_messages(bus, keys.plant_status, PlantStatus, plant_status.append)]
        gcs = Gcs(INSTANCE)
        wait_for(lambda: steps.seen > 300, 60, "the plant stepping")
        solver = _children(svc.autopilot.pid)  # the learning's solver process
        procs = {"plant": svc.plant.pid, "autopilot": svc.autopilot.pid,
                 **({"solver": solver[0]} if solver else {})}
        rss: list[dict[str, float]] = []
        state: list[float] = []
        runs: list[tuple[int, str, str]] = []
        warm_rss = warm_state = None
        changes = 0
        t_wall = time.monotonic()
        tick = 1  # simulated minutes: a setpoint change on each, learning on every tenth
        while steps.sim_s < sim_s:
            t_tick = tick * MINUTE_S
            wait_for(lambda t=t_tick: steps.sim_s >= t, 600, f"sim time {t_tick:.0f} s")
            if tick % LEARN_EVERY_MIN == 0:
                ack, text, waited = learn(gcs, _SimClock(steps), max_wait_sim_s=600.0)
                verdict = {mavutil.mavlink.MAV_RESULT_ACCEPTED: "applied"}.get(
                    ack.result, f"result {ack.result}")
                runs.append((tick, verdict, text))
                if verbose:
                    print(f"  minute {tick:3d}: learning {verdict}: {text} (waited "
                          f"{waited:.0f} s sim for steady flight)", flush=True)
            else:
                target = SETPOINTS_M_S[tick % 2]
                ack = gcs.command(mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, target, -1)
                if ack.result != mavutil.mavlink.MAV_RESULT_ACCEPTED:
                    runs.append((tick, f"setpoint {target} refused", " ".join(gcs.texts)))
                changes += 1
            rss.append({k: _rss_mb(p) for k, p in procs.items()})
            state.append(_dir_mb(state_dir))
            if warm_rss is None and tick >= LEARN_EVERY_MIN:  # the first run is behind
                warm_rss, warm_state = rss[-1], state[-1]
            if verbose and tick % 5 == 0:
                print(f"  minute {tick:3d} (sim {steps.sim_s:6.0f} s, wall "
                      f"{time.monotonic() - t_wall:5.0f} s): RSS "
                      + ", ".join(f"{k} {v:.1f} MB" for k, v in rss[-1].items())
                      + f"; state {state[-1]:.2f} MB", flush=True)
            # The next minute mark still ahead (a learning run takes several minutes).
            tick = max(tick + 1, int(steps.sim_s // MINUTE_S) + 1)
        status = plant_status[-1] if plant_status else None
        warm_rss = warm_rss or rss[0]
        warm_state = warm_state if warm_state is not None else state[0]
        return {
            "steps_seen": steps.seen, "lost": steps.lost, "duplicated": steps.duplicated,
            "sim_s": steps.sim_s, "wall_s": time.monotonic() - t_wall,
            "timeouts": status.command_timeouts if status else None,
            "late": status.commands_late if status else None,
            "rss_warm": warm_rss, "rss_end": rss[-1],
            "growth_mb": {k: rss[-1][k] - warm_rss[k] for k in rss[-1]},
            "state_warm_mb": warm_state, "state_end_mb": state[-1], "runs": runs,
            "setpoint_changes": changes,
        }
    finally:
        for s in subs:
            s.close()
        if gcs is not None:
            gcs.close()
        if bus is not None:
            bus.close()
        svc.stop()


class _SimClock:
    """What ``campaigns.learn`` needs of an observer: the simulated time and a wait on it."""

    def __init__(self, steps: StepWatch) -> None:
        self.steps = steps

    def sim_time(self) -> float:
        return self.steps.sim_s

    def wait_sim_time(self, t_s: float, timeout_s: float) -> None:
        wait_for(lambda: self.steps.sim_s >= t_s, timeout_s, f"sim time {t_s} s")


def verdicts(r: dict) -> list[str]:
    """The bars missed (empty: all held)."""
    bad = []
    for k, g in r["growth_mb"].items():
        if not g <= RSS_GROWTH_BAR_MB:
            bad.append(f"{k} resident memory grew {g:.1f} MB after warm-up")
    if r["lost"] or r["duplicated"]:
        bad.append(f"{r['lost']} steps lost, {r['duplicated']} duplicated")
    if r["timeouts"]:
        bad.append(f"{r['timeouts']} lockstep timeouts")
    if r["state_end_mb"] > r["state_warm_mb"] + STATE_GROWTH_BAR_MB:
        bad.append(f"state directory grew from {r['state_warm_mb']:.2f} to "
                   f"{r['state_end_mb']:.2f} MB")
    for minute, verdict, text in r["runs"]:
        if verdict != "applied" and not text:
            bad.append(f"minute {minute}: {verdict} without a reason")
    return bad


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.soak", description=__doc__.splitlines()[0])
    p.add_argument("--sim-s", type=float, default=3600.0, help="simulated seconds (3600)")
    a = p.parse_args(argv)
    if not a.sim_s >= MINUTE_S * (LEARN_EVERY_MIN + 1):
        print(f"python -m bench.soak: error: --sim-s must be at least "
              f"{MINUTE_S * (LEARN_EVERY_MIN + 1):.0f} (one learning run and a minute)",
              file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        state = Path(tmp) / "state"
        r = soak(a.sim_s, Path(tmp), state)
    applied = sum(v == "applied" for _, v, _ in r["runs"])
    print(f"soak: {r['sim_s']:.0f} s simulated ({r['steps_seen']} Sensors steps seen) in "
          f"{r['wall_s']:.0f} s wall; steps lost {r['lost']}, duplicated {r['duplicated']}; "
          f"plant: {r['timeouts']} lockstep timeouts, {r['late']} late commands")
    print("resident memory after warm-up -> end: " + ", ".join(
        f"{k} {r['rss_warm'][k]:.1f} -> {r['rss_end'][k]:.1f} MB ({r['growth_mb'][k]:+.1f})"
        for k in r["rss_end"]))
    print(f"state directory: {r['state_warm_mb']:.2f} MB after the first learning run, "
          f"{r['state_end_mb']:.2f} MB at the end")
    learning = [x for x in r["runs"] if not x[1].startswith("setpoint")]
    print(f"{r['setpoint_changes']} setpoint changes; learning runs: {applied} applied of "
          f"{len(learning)}"
          + "".join(f"; minute {m}: {v} ({t})" for m, v, t in r["runs"] if v != "applied"))
    bad = verdicts(r)
    for b in bad:
        print(f"soak: FAILED: {b}")
    return 1 if bad else 0


if __name__ == "__main__":
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    sys.exit(main())
