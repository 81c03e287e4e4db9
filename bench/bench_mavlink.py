"""MAVLink endpoint benchmarks against the demo process (endpoint + FakeVehicle) on loopback.

- command-ack latency p50/p99 with three clients at once (UDP gcs, UDP api, TCP), each sending
  DO_CHANGE_SPEED at 20 Hz; baseline: the round trip of a raw UDP echo process (same run).
  Goal: p99 <= 50 ms.
- full parameter download: pymavlink (PARAM_REQUEST_LIST until all arrived) and MAVSDK
  (``param.get_all_params``); baseline: 48 raw UDP echo round trips. Goal: <= 1 s.
- telemetry rates on a link nobody reconfigures (gcs2), measured over 10 s against the
  configured TEL_*_HZ defaults. Goal: within 5 %.
"""

from __future__ import annotations

import json
import os
import select
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from autopilot.mavlink.codec import mavlink, new_mavlink, pack, parse
from autopilot.mavlink.links import LinkPlan
from autopilot.parameters import PARAMETERS, ParameterStore
from bench.common import BenchRow

REPO = Path(__file__).resolve().parents[1]
INSTANCE = 58
HOST = "127.0.0.1"
ECHO_SERVER = (
    "import socket,sys\n"
    "s=socket.socket(socket.AF_INET,socket.SOCK_DGRAM);s.bind(('127.0.0.1',0))\n"
    "print(s.getsockname()[1],flush=True)\n"
    "while True:\n"
    "    d,a=s.recvfrom(65535)\n"
    "    if d==b'quit': break\n"
    "    s.sendto(d,a)\n"
)


def _start_demo(state_dir: str) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-m", "autopilot.mavlink.demo", "--instance", str(INSTANCE),
         "--state-dir", state_dir, "--duration-s", "180"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env=dict(os.environ, PYTHONUNBUFFERED="1"))
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline:
        r, _, _ = select.select([proc.stdout], [], [], 0.5)
        if r and "up" in proc.stdout.readline():
            return proc
    proc.kill()
    raise RuntimeError("demo did not start")


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


def _percentile(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


class _Client:
    """A raw client: pymavlink codec over one socket (UDP to a port, or TCP)."""

    def __init__(self, sysid: int, udp_port: int | None = None, tcp_port: int | None = None,
                 listen_port: int | None = None):
        self.tx, self.rx = new_mavlink(sysid, 190), new_mavlink(sysid, 190)
        self.sysid = sysid
        if tcp_port is not None:
            self.sock = socket.create_connection((HOST, tcp_port), timeout=5)
            self.dest = None
        else:
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.bind((HOST, listen_port or 0))
            self.dest = (HOST, udp_port)
        self.sock.setblocking(False)

    def send(self, msg) -> None:
        data = pack(self.tx, msg)
        if self.dest is None:
            self.sock.sendall(data)
        else:
            self.sock.sendto(data, self.dest)

    def read(self) -> list:
        try:
            data = self.sock.recv(65535)
        except (BlockingIOError, InterruptedError):
            return []
        return parse(self.rx, data)[0]

    def close(self) -> None:
        self.sock.close()


def _ack_latency(plan: LinkPlan, n_per_client: int = 200) -> list[float]:
    gcs, api = plan.udp[0], plan.udp[1]
    clients = [_Client(201, gcs.bind_port, listen_port=gcs.peer_port),
               _Client(202, api.bind_port, listen_port=api.peer_port),
               _Client(203, tcp_port=plan.tcp_port)]
    latencies: list[float] = []
    pending: dict[int, float] = {}
    sent = [0, 0, 0]
    period = 0.05
    next_send = [time.monotonic() + 0.3 + 0.017 * k for k in range(3)]
    deadline = time.monotonic() + n_per_client * period + 5.0
    try:
        while time.monotonic() < deadline and (min(sent) < n_per_client or pending):
            now = time.monotonic()
            for k, c in enumerate(clients):
                if sent[k] < n_per_client and now >= next_send[k]:
                    v = 20.0 + (sent[k] % 5)  # a new value each time: executed, not deduped
                    pending[c.sysid] = time.perf_counter()
                    c.send(mavlink.MAVLink_command_long_message(
                        plan.system_id, 1, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 0, v, 0,
                        0, 0, 0, 0))
                    sent[k] += 1
                    next_send[k] += period
            ready, _, _ = select.select([c.sock for c in clients], [], [], 0.005)
            for c in clients:
                if c.sock not in ready:
                    continue
                for m in c.read():
                    if (m.get_type() == "COMMAND_ACK" and m.target_system == c.sysid
                            and c.sysid in pending):
                        latencies.append(time.perf_counter() - pending.pop(c.sysid))
    finally:
        for c in clients:
            c.close()
    return latencies


def _udp_echo_rtts(n: int) -> list[float]:
    proc = subprocess.Popen([sys.executable, "-c", ECHO_SERVER], stdout=subprocess.PIPE,
                            text=True)
    try:
        port = int(proc.stdout.readline())
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.settimeout(2)
        payload = bytes(60)
        rtts = []
        for _ in range(n):
            t0 = time.perf_counter()
            s.sendto(payload, (HOST, port))
            s.recvfrom(65535)
            rtts.append(time.perf_counter() - t0)
        s.sendto(b"quit", (HOST, port))
        s.close()
        return rtts
    finally:
        proc.wait(5)


def _pymavlink_param_download(plan: LinkPlan) -> float:
    c = _Client(204, tcp_port=plan.tcp_port)
    try:
        t0 = time.perf_counter()
        c.send(mavlink.MAVLink_param_request_list_message(plan.system_id, 1))
        seen: set[int] = set()
        deadline = time.monotonic() + 5
        while len(seen) < len(PARAMETERS) and time.monotonic() < deadline:
            select.select([c.sock], [], [], 0.05)
            seen.update(m.param_index for m in c.read() if m.get_type() == "PARAM_VALUE")
        return time.perf_counter() - t0 if len(seen) == len(PARAMETERS) else float("inf")
    finally:
        c.close()


def _mavsdk_param_download(plan: LinkPlan) -> float:
    proc = subprocess.run(
        [sys.executable, "-m", "tests.integration.mavlink.mavsdk_client",
         str(plan.udp[1].peer_port), "21.0", "0.5"], cwd=REPO, capture_output=True, text=True,
        timeout=90)
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return float(json.loads(line[7:]).get("param_download_s", float("nan")))
    return float("nan")


def _rates(plan: LinkPlan, duration_s: float = 10.0) -> dict[str, float]:
    """Stream rates from arrival times: (n - 1) / (last - first) per message type. Counting
    over a window quantizes a 1 Hz stream to 10 % in 10 s (10 or 11 arrivals)."""
    c = _Client(205, listen_port=plan.udp[2].peer_port)
    arrivals: dict[str, list[float]] = {}
    try:
        t_end = time.monotonic() + 1.0  # settle
        while time.monotonic() < t_end:
            select.select([c.sock], [], [], 0.05)
            c.read()
        t0 = time.monotonic()
        while time.monotonic() - t0 < duration_s:
            select.select([c.sock], [], [], 0.05)
            now = time.monotonic()
            for m in c.read():
                if m.get_type() == "NAMED_VALUE_FLOAT" and m.name != "AS_SP":
                    continue  # five names per send: count the send once
                arrivals.setdefault(m.get_type(), []).append(now)
    finally:
        c.close()
    return {k: (len(v) - 1) / (v[-1] - v[0]) for k, v in arrivals.items()
            if len(v) > 2 and v[-1] > v[0]}


def run() -> list[BenchRow]:
    plan = LinkPlan.for_instance(INSTANCE)
    rows: list[BenchRow] = []
    echo = _udp_echo_rtts(500)
    echo_ms = statistics.median(echo) * 1e3
    with tempfile.TemporaryDirectory() as state:
        proc = _start_demo(state)
        try:
            time.sleep(1.0)
            rates = _rates(plan)
            lat = _ack_latency(plan)
            p_dl = _pymavlink_param_download(plan)
            m_dl = _mavsdk_param_download(plan)
        finally:
            _stop(proc)
    p50, p99 = _percentile(lat, 0.5) * 1e3, _percentile(lat, 0.99) * 1e3
    note = f"{len(lat)} acks from 3 clients at 20 Hz each (UDP gcs, UDP api, TCP)"
    rows.append(BenchRow("mavlink command ack latency p99", p99, "ms", "udp echo rtt median",
                         echo_ms, echo_ms / p99, "<= 50 ms", note))
    rows.append(BenchRow("mavlink command ack latency p50", p50, "ms", "udp echo rtt median",
                         echo_ms, echo_ms / p50, "", note))
    base_dl = sum(echo[:len(PARAMETERS)])
    for name, t in (("pymavlink codec, TCP", p_dl), ("MAVSDK get_all_params", m_dl)):
        rows.append(BenchRow(f"mavlink param download ({name})", t, "s",
                             f"{len(PARAMETERS)} udp echo rtts", base_dl, base_dl / t,
                             "<= 1 s", f"{len(PARAMETERS)} parameters"))
    defaults = ParameterStore()
    configured = {"SYS_STATUS": "TEL_SYS_HZ", "VFR_HUD": "TEL_HUD_HZ",
                  "ATTITUDE": "TEL_ATT_HZ", "GLOBAL_POSITION_INT": "TEL_POS_HZ",
                  "GPS_RAW_INT": "TEL_GPS_HZ", "SYSTEM_TIME": "TEL_TIME_HZ",
                  "EXTENDED_SYS_STATE": "TEL_EXT_HZ", "NAMED_VALUE_FLOAT": "TEL_NVF_HZ"}
    rows.append(BenchRow("mavlink rate HEARTBEAT", rates.get("HEARTBEAT", 0.0), "Hz",
                         "configured", 1.0, rates.get("HEARTBEAT", 0.0) / 1.0,
                         "within 5 %", "ratio = measured / configured"))
    for msg, param in configured.items():
        want = float(defaults.get(param))
        got = rates.get(msg, 0.0)
        rows.append(BenchRow(f"mavlink rate {msg}", got, "Hz", "configured", want,
                             got / want, "within 5 %", "ratio = measured / configured"))
    return rows


if __name__ == "__main__":
    from bench.common import format_table

    print(format_table(run()))
