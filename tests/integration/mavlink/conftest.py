"""Start the MAVLink demo (endpoint + FakeVehicle) as a real process on loopback.

Every test module uses its own instance number; the numbers are chosen so that no two share any
UDP port (instance N pushes to 14540+N, 14550+N and 14551+N, so N and N+1, N+10 collide):
34 pymavlink, 36 restart, 38 MAVProxy, 50 MAVSDK, 52 three clients, 54 robustness, 56 signing,
58 the benchmark. The process is bounded by ``--duration-s`` and stopped by PID.
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from autopilot.mavlink.links import LinkPlan

REPO = Path(__file__).resolve().parents[3]
VENV_BIN = Path(sys.executable).parent
MAVPROXY = VENV_BIN / "mavproxy.py"


class Demo:
    def __init__(self, proc: subprocess.Popen, instance: int, state_dir: Path, tlog: Path):
        self.proc = proc
        self.plan = LinkPlan.for_instance(instance)
        self.state_dir = state_dir
        self.tlog = tlog

    @property
    def sysid(self) -> int:
        return self.plan.system_id

    def udp(self, name: str):
        return next(u for u in self.plan.udp if u.name == name)

    @property
    def tcp_port(self) -> int:
        return self.plan.tcp_port


@contextmanager
def run_demo(instance: int, state_dir: Path, *extra: str, duration_s: float = 150.0):
    tlog = state_dir / f"demo-{instance}.tlog"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "autopilot.mavlink.demo", "--instance", str(instance),
         "--state-dir", str(state_dir), "--tlog", str(tlog), "--duration-s", str(duration_s),
         *extra],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        deadline = time.monotonic() + 15.0
        banner = ""
        while time.monotonic() < deadline and "up" not in banner:
            r, _, _ = select.select([proc.stdout], [], [], 0.5)
            if r:
                line = proc.stdout.readline()
                if not line:
                    break
                banner += line
        if "up" not in banner:
            raise RuntimeError(f"demo did not start: {banner!r} rc={proc.poll()}")
        yield Demo(proc, instance, state_dir, tlog)
    finally:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def connect_pymavlink(url: str, sysid: int = 255):
    from pymavlink import mavutil

    m = mavutil.mavlink_connection(url, source_system=sysid, source_component=190,
                                   dialect="ardupilotmega")
    return m


def wait_heartbeat_from(m, sysid: int, timeout_s: float = 5.0):
    """The first HEARTBEAT from ``sysid`` (other helpers' vehicles may share a port), and aim
    the connection's default target at it."""
    hb = wait_msg(m, "HEARTBEAT", timeout_s, lambda h: h.get_srcSystem() == sysid)
    if hb is not None:
        m.target_system, m.target_component = sysid, 1
        m.expected_sysid = sysid  # wait_msg then ignores every other system
    return hb


def wait_msg(m, type_, timeout_s=3.0, cond=lambda msg: True, sysid: int | None = None):
    """The first ``type_`` message satisfying ``cond`` from ``sysid`` (default: the system
    :func:`wait_heartbeat_from` found), or None after the timeout."""
    if sysid is None:
        sysid = getattr(m, "expected_sysid", None)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = m.recv_match(type=type_, blocking=True, timeout=max(0.01, deadline -
                                                                 time.monotonic()))
        if msg is not None and cond(msg) and (sysid is None or msg.get_srcSystem() == sysid):
            return msg
    return None


@pytest.fixture
def demo_factory(tmp_path):
    return lambda instance, *extra: run_demo(instance, tmp_path, *extra)


def run_mavsdk_client(port: int, speed_m_s: float = 25.0, hold_s: float = 4.0,
                      timeout_s: float = 75.0) -> dict:
    """Run the MAVSDK session in a subprocess and return its findings."""
    import json

    proc = subprocess.run(
        [sys.executable, "-m", "tests.integration.mavlink.mavsdk_client", str(port),
         str(speed_m_s), str(hold_s)], cwd=REPO, capture_output=True, text=True,
        timeout=timeout_s)
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT "):])
    raise AssertionError(f"MAVSDK client failed rc={proc.returncode}\n{proc.stdout[-3000:]}\n"
                         f"{proc.stderr[-3000:]}")


@contextmanager
def run_sitl(instance: int, state_dir: Path, duration_s: float = 200.0):
    """The whole emulator (``python -m autopilot sitl``) with the ``Demo`` interface.

    The plant runs in its own process under it; SIGINT stops both (bounded by a kill).
    """
    import socket as _socket

    with _socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        zenoh_port = s.getsockname()[1]
    log = state_dir / f"sitl-{instance}.log"
    out = open(log, "w")  # noqa: SIM115 - closed below
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "autopilot", "sitl", "--instance", str(instance),
         "--zenoh-port", str(zenoh_port), "--state-dir", str(state_dir / "sitl-state")],
        cwd=REPO, stdout=out, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and "tcp   listening" not in log.read_text():
            if proc.poll() is not None:
                raise RuntimeError(f"emulator did not start: {log.read_text()[-2000:]}")
            time.sleep(0.2)
        yield Demo(proc, instance, state_dir, log)
    finally:
        if proc.poll() is None:
            proc.send_signal(2)  # SIGINT, as Ctrl-C on `make run`
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
        out.close()
