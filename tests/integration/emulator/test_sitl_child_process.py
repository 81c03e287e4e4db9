"""``python -m autopilot sitl`` killed outright (SIGKILL, no cleanup) takes its plant child
with it (Linux parent-death signal): a leaked plant was seen once after a failed test."""

from __future__ import annotations

import os
import time

import pytest

from bench.system import Process, free_tcp_port, wait_for

pytestmark = pytest.mark.integration
INSTANCE = 130  # no port shared with any other test instance (N+1, N+10, N+-40 rules)


def _children(pid: int) -> list[int]:
    path = f"/proc/{pid}/task/{pid}/children"
    with open(path) as f:
        return [int(c) for c in f.read().split()]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_killing_the_emulator_stops_its_plant(tmp_path):
    sitl = Process("sitl", ["-m", "autopilot", "sitl", "--instance", str(INSTANCE),
                            "--zenoh-port", str(free_tcp_port()), "--state-dir",
                            str(tmp_path / "state")], tmp_path)
    try:
        wait_for(lambda: "tcp   listening" in sitl.log(), 60, "the emulator's MAVLink links")
        plants = _children(sitl.pid)
        assert len(plants) == 1
        sitl.kill9()
        deadline = time.monotonic() + 10.0
        while _alive(plants[0]) and time.monotonic() < deadline:
            time.sleep(0.05)
        alive = _alive(plants[0])
        if alive:  # do not leak it from the test either
            os.kill(plants[0], 9)
        assert not alive, "the plant outlived the emulator"
    finally:
        sitl.stop()
