"""The MAVLink demo (endpoint + fake vehicle) as a real process on loopback for gcs_tools.

Instance 70 (system id 71; GCS push 18640 -> 14620, API 14650 -> 14610, gcs2 -> 14621, TCP 6460)
shares no port with the MAVLink tests' instances (34..58: their 14540/14550/14551/14580/18570 + N
ports and 5760 + 10 N). One process per session, bounded by --duration-s, stopped by PID.
"""

from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
INSTANCE = 70
SYSID = INSTANCE + 1
UDPIN = f"udpin:127.0.0.1:{14550 + INSTANCE}"
UDPOUT = f"udpout:127.0.0.1:{18570 + INSTANCE}"
TCP = f"tcp:127.0.0.1:{5760 + 10 * INSTANCE}"
NO_VEHICLE = "udpin:127.0.0.1:14699"  # nothing pushes here


@dataclass
class Demo:
    proc: subprocess.Popen
    state_dir: Path


@pytest.fixture(scope="session")
def demo(tmp_path_factory):
    state = tmp_path_factory.mktemp("gcs-demo")
    banner = state / "demo.out"
    with open(banner, "w") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "autopilot.mavlink.demo", "--instance", str(INSTANCE),
             "--state-dir", str(state), "--duration-s", "400"],
            cwd=REPO, stdout=out, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 15.0
        while time.monotonic() < deadline and "up" not in banner.read_text():
            if proc.poll() is not None:
                break
            time.sleep(0.1)
        if "up" not in banner.read_text():
            raise RuntimeError(f"demo did not start: {banner.read_text()!r} rc={proc.poll()}")
        yield Demo(proc, state)
    finally:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


@pytest.fixture
def observer(demo):
    """An independent pymavlink connection (TCP) to check what the vehicle really does."""
    from pymavlink import mavutil

    m = mavutil.mavlink_connection(TCP, source_system=250, source_component=190,
                                   dialect="ardupilotmega")
    assert m.wait_heartbeat(timeout=5) is not None
    yield m
    m.close()


def wait_for(m, type_, cond, timeout_s=8.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = m.recv_match(type=type_, blocking=True, timeout=0.5)
        if msg is not None and cond(msg):
            return msg
    return None


def read_param(m, name, timeout_s=3.0):
    # What came before the request first: a change broadcast earlier (PARAM_VALUE on every
    # link) may still wait in the socket and would read as the answer.
    while m.recv_match(blocking=False) is not None:
        pass
    for _ in range(3):
        m.mav.param_request_read_send(SYSID, 1, name.encode(), -1)
        pv = wait_for(m, "PARAM_VALUE", lambda p: p.param_id == name, timeout_s / 3)
        if pv is not None:
            return pv.param_value
    return None
