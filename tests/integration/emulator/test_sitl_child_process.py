"""``python -m autopilot sitl`` killed outright (SIGKILL, no cleanup) takes its children with
it, the plant and the learning's solver process (Linux parent-death signal): a leaked plant
was seen once after a failed test."""

from __future__ import annotations

import os
import time

import pytest

from hfa_harness.system import Process, free_tcp_port, process_alive, wait_for

pytestmark = pytest.mark.integration
INSTANCE = 130  # no port shared with any other test instance (N+1, N+10, N+-40 rules)


def _children(pid: int) -> list[int]:
    path = f"/proc/{pid}/task/{pid}/children"
    with open(path) as f:
        return [int(c) for c in f.read().split()]


def _cmdline(pid: int) -> str:
    with open(f"/proc/{pid}/cmdline", "rb") as f:
        return f.read().replace(b"\0", b" ").decode()




def test_killing_the_emulator_stops_its_plant(tmp_path):
    sitl = Process("sitl", ["-m", "autopilot", "sitl", "--instance", str(INSTANCE),
                            "--zenoh-port", str(free_tcp_port()), "--state-dir",
                            str(tmp_path / "state")], tmp_path)
    try:
        wait_for(lambda: "tcp   listening" in sitl.log(), 60, "the emulator's MAVLink links")
        kids = {pid: _cmdline(pid) for pid in _children(sitl.pid)}
        roles = sorted("plant" if "plant_sim" in c else "solver" if "solver_process" in c
                       else c for c in kids.values())
        assert roles == ["plant", "solver"], kids  # nothing else (no resource tracker)
        sitl.kill9()
        deadline = time.monotonic() + 10.0
        while any(process_alive(p) for p in kids) and time.monotonic() < deadline:
            time.sleep(0.05)
        alive = [kids[p] for p in kids if process_alive(p)]
        for p in kids:  # do not leak one from the test either
            if process_alive(p):
                os.kill(p, 9)
        assert not alive, f"outlived the emulator: {alive}"
    finally:
        sitl.stop()
