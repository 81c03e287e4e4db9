"""Issue 12, item 2: every entry point exits within 2 s of SIGTERM or SIGINT sent at a random
moment, 200 times in all, and leaves no child process.

Each round starts one entry point, waits until it says it is up (start-up is timed apart),
waits a random 0-0.8 s, and sends SIGTERM or SIGINT, in a quarter of the rounds a burst of
2-5 mixed signals a few milliseconds apart (Ctrl-C in a terminal and the emulator's own
SIGTERM to its plant arrive like that). The stop time runs from the first signal to the
exit. Two workers run rounds side by side (entry points of disjoint ports) to keep the test
to a few minutes on two cores.
"""

from __future__ import annotations

import os
import random
import signal
import statistics
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from hfa_harness.system import REPO, process_alive

from .entry_points import entry_point, write_replay_recording

pytestmark = [pytest.mark.integration, pytest.mark.timeout(900)]
STOP_BUDGET_S = 2.0
START_TIMEOUT_S = 60.0
SEED = int(os.environ.get("HFA_STOP_SEED", "12"))
# 200 rounds in all; each worker's entry points share no port with the other's.
WORKERS = (
    {"plant run": 30, "autopilot run": 30, "router": 25, "hil device": 30},
    {"autopilot sitl": 30, "hil record": 25, "hil replay": 30},
)


@dataclass
class Round:
    name: str
    signals: list[str]
    start_s: float
    stop_s: float
    rc: int | None
    clean: bool
    children_left: list[int]
    log_tail: str


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            tasks = os.listdir(f"/proc/{p}/task")
        except FileNotFoundError:
            continue
        for t in tasks:
            try:
                with open(f"/proc/{p}/task/{t}/children") as f:
                    kids = [int(c) for c in f.read().split()]
            except FileNotFoundError:
                continue
            out += kids
            todo += kids
    return out




def _one_round(name: str, tmp: Path, recording: Path, rng: random.Random, k: int) -> Round:
    ep = entry_point(name, tmp, recording)
    log_path = tmp / f"{name.replace(' ', '-')}-{k}.log"
    with open(log_path, "w") as log:
        t0 = time.monotonic()
        proc = subprocess.Popen([sys.executable, *ep.argv], cwd=REPO, stdout=log,
                                stderr=subprocess.STDOUT,
                                env=dict(os.environ, PYTHONUNBUFFERED="1"))
    try:
        while ep.ready not in log_path.read_text():
            if proc.poll() is not None or time.monotonic() - t0 > START_TIMEOUT_S:
                return Round(name, [], time.monotonic() - t0, float("nan"), proc.poll(),
                             False, [], "did not come up: " + log_path.read_text()[-1500:])
            time.sleep(0.02)
        start_s = time.monotonic() - t0
        time.sleep(rng.uniform(0.0, 0.8))
        kids = _descendants(proc.pid)
        burst = rng.randint(2, 5) if rng.random() < 0.25 else 1
        sigs = [rng.choice((signal.SIGTERM, signal.SIGINT)) for _ in range(burst)]
        t_sig = time.monotonic()
        for i, s in enumerate(sigs):
            if i:
                time.sleep(rng.uniform(0.0, 0.02))
            if proc.poll() is None:
                proc.send_signal(s)
        try:
            proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            pass
        stop_s = time.monotonic() - t_sig
        left = [c for c in kids if process_alive(c)]
        text = log_path.read_text()
        clean = proc.returncode == ep.clean_rc and ep.done in text and "Traceback" not in text
        return Round(name, [s.name for s in sigs], start_s, stop_s, proc.returncode, clean,
                     left, "" if clean and stop_s <= STOP_BUDGET_S else text[-1500:])
    finally:
        if proc.poll() is None:  # a failed round: take it down with its children
            for c in _descendants(proc.pid):
                os.kill(c, signal.SIGKILL)
            proc.kill()
            proc.wait(10)


def _worker(plan: dict[str, int], tmp: Path, recording: Path, seed: int,
            results: list[Round]) -> None:
    rng = random.Random(seed)
    names = [n for n, count in plan.items() for _ in range(count)]
    rng.shuffle(names)
    for k, name in enumerate(names):
        r = _one_round(name, tmp, recording, rng, k)
        results.append(r)
        for c in r.children_left:  # never leak one from the test either
            try:
                os.kill(c, signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_every_entry_point_stops_within_2_s_of_a_signal_at_a_random_moment(tmp_path):
    recording = write_replay_recording(tmp_path / "replay.hfar")
    results: list[list[Round]] = [[] for _ in WORKERS]
    t0 = time.monotonic()
    threads = []
    for i, plan in enumerate(WORKERS):
        (tmp_path / f"w{i}").mkdir()
        threads.append(threading.Thread(target=_worker, args=(
            plan, tmp_path / f"w{i}", recording, SEED * 10 + i, results[i]), daemon=True))
    for t in threads:
        t.start()
    for t in threads:
        t.join(850.0)
    rounds = [r for rs in results for r in rs]
    print(f"\n{len(rounds)} rounds in {time.monotonic() - t0:.0f} s (seed {SEED}); "
          f"{sum(len(r.signals) > 1 for r in rounds)} with a burst of signals")
    print(f"{'entry point':16s} {'n':>3s} {'start med/max s':>16s} {'stop med/max s':>15s}")
    for name in sorted({r.name for r in rounds}):
        rs = [r for r in rounds if r.name == name]
        starts, stops = [r.start_s for r in rs], [r.stop_s for r in rs]
        print(f"{name:16s} {len(rs):3d} {statistics.median(starts):7.2f} / {max(starts):5.2f}"
              f" {statistics.median(stops):7.3f} / {max(stops):5.3f}")
    assert len(rounds) == sum(sum(p.values()) for p in WORKERS) == 200
    bad = [r for r in rounds if not r.clean or r.stop_s > STOP_BUDGET_S or r.children_left]
    assert not bad, "\n\n".join(
        f"{r.name} {r.signals}: stop {r.stop_s:.2f} s, rc={r.rc}, clean={r.clean}, "
        f"children left {r.children_left}\n{r.log_tail}" for r in bad[:5])
