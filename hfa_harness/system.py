"""Run the plant and the autopilot as real processes on loopback, and watch them.

Shared by the integration tests, the benchmarks (``bench_fleet``, ``bench_realtime``, the soak),
the services ladder (``studies.noise_ladder_services``) and the report (``report/build.py``).

- ``Services``: starts ``python -m plant_sim run`` (zenoh listener on a free
  port) and ``python -m autopilot run`` (connecting to it, MAVLink on a given
  instance), logs to files, stops both by PID.
- ``Observer``: a zenoh peer on the same endpoint recording ``GroundTruth``
  (time, airspeed) and the latest ``AutopilotStatus`` / ``PlantStatus``.
- ``Gcs``: a pymavlink client on the instance's GCS port with acked commands
  and parameter get/set.
Every wait is bounded in wall time.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

from pymavlink import mavutil

from gcs_tools.protocol import text_of
from gcs_tools.statustext import TextAssembler
from hfa_bus import (
    AutopilotMode,
    AutopilotStatus,
    GroundTruth,
    Keys,
    LearningPhase,
    PlantStatus,
    ZenohBus,
    ZenohConfig,
    subscribe_messages,
)
from hfa_bus.units import M_TO_FT

REPO = Path(__file__).resolve().parents[1]
TEXT_AFTER_ACK_S = 0.3
"""A refusal's STATUSTEXT follows its COMMAND_ACK: how long to listen for it."""
RESEND_S = 1.0
"""A command not acked in this long is sent again (MAVSDK: 0.5 s; the autopilot's dedup
window is 1.5 s)."""


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(predicate, timeout_s: float, what: str, poll_s: float = 0.05):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(poll_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


class Process:
    """A child process with its output in a log file; stopped by PID."""

    def __init__(self, name: str, argv: list[str], log_dir: Path, env: dict | None = None):
        self.name = name
        self.log_path = log_dir / f"{name}.log"
        self._log = open(self.log_path, "w")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(
            [sys.executable, *argv], cwd=REPO, stdout=self._log, stderr=subprocess.STDOUT,
            env=dict(os.environ, PYTHONUNBUFFERED="1", **(env or {})))

    @property
    def pid(self) -> int:
        return self.proc.pid

    def kill9(self) -> None:
        os.kill(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=10)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        self._log.close()

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()


class Observer:
    """Records ground truth and status from the bus (a zenoh peer of its own)."""

    def __init__(self, endpoints: tuple[str, ...], vehicle: str = "vfa1"):
        self.bus = ZenohBus.open(ZenohConfig(connect=tuple(endpoints)))
        keys = Keys(vehicle)
        self.truth: list[tuple[float, float]] = []  # (sim time s, V ft/s)
        self.rows: list[GroundTruth] = []  # every GroundTruth message (SI), for plots
        self.status: AutopilotStatus | None = None
        self.phases: list[tuple[float, LearningPhase]] = []
        """(sim time s, learning phase) of every AutopilotStatus (2 Hz)."""
        self.plant: PlantStatus | None = None
        self._lock = threading.Lock()
        self._subs = [
            subscribe_messages(self.bus, keys.ground_truth, GroundTruth, self._on_truth),
            subscribe_messages(self.bus, keys.autopilot_status, AutopilotStatus,
                               self._on_status),
            subscribe_messages(self.bus, keys.plant_status, PlantStatus,
                               lambda m: setattr(self, "plant", m)),
        ]

    def _on_truth(self, m: GroundTruth) -> None:
        with self._lock:
            if self.truth and m.time_ns * 1e-9 < self.truth[-1][0]:
                self.truth.clear()  # the plant restarted or reset
                self.rows.clear()
                self.phases.clear()
            self.truth.append((m.time_ns * 1e-9, m.airspeed_m_s * M_TO_FT))
            self.rows.append(m)

    def _on_status(self, m: AutopilotStatus) -> None:
        self.status = m
        with self._lock:
            self.phases.append((m.time_ns * 1e-9, LearningPhase(m.learning_phase)))

    def excitation_span(self, t0: float, t1: float) -> tuple[float, float] | None:
        """Sim times within [t0, t1] that hold the excitation: from the last status before
        the first that said EXCITATION to the first after the last that did (a superset:
        the status comes at 2 Hz of wall time, which in lockstep is seconds of sim time)."""
        with self._lock:
            seen = [(t, p) for t, p in self.phases if t0 <= t <= t1]
        idx = [i for i, (_t, p) in enumerate(seen) if p is LearningPhase.EXCITATION]
        if not idx:
            return None
        start = seen[idx[0] - 1][0] if idx[0] > 0 else t0
        end = seen[idx[-1] + 1][0] if idx[-1] + 1 < len(seen) else t1
        return start, end

    def sim_time(self) -> float:
        with self._lock:
            return self.truth[-1][0] if self.truth else -1.0

    def window(self, t0: float, t1: float) -> list[tuple[float, float]]:
        with self._lock:
            return [(t, v) for t, v in self.truth if t0 <= t <= t1]

    def wait_sim_time(self, t_s: float, timeout_s: float) -> None:
        wait_for(lambda: self.sim_time() >= t_s, timeout_s, f"sim time {t_s} s")

    def close(self) -> None:
        for s in self._subs:
            s.close()
        self.bus.close()


class Gcs:
    """pymavlink client on the autopilot's GCS push port of ``instance``."""

    def __init__(self, instance: int):
        self.m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{14550 + instance}",
                                            source_system=255, source_component=190)
        self.hb = self.m.wait_heartbeat(timeout=20)
        if self.hb is None:
            raise AssertionError("no heartbeat from the autopilot")
        self.target = (self.m.target_system, self.m.target_component)
        self.texts: list[str] = []
        """STATUSTEXTs seen while waiting for acks (the reasons of refusals), whole."""
        self._assembler = TextAssembler()

    def command(self, command: int, *params: float, timeout_s: float = 5.0,
                final: bool = True):
        """COMMAND_LONG; returns the final COMMAND_ACK (IN_PROGRESS acks are skipped).

        What is already buffered is read first (STATUSTEXTs kept): a socket left unread while
        a test waits on the bus fills with telemetry, and the kernel drops the ack that comes
        into a full buffer. The command is sent again every :data:`RESEND_S` until an ack of it
        comes, as MAVSDK does; the autopilot answers a repeat within its dedup window with the
        stored reply (a learn run with IN_PROGRESS) and does not execute it twice.
        """
        p = list(params) + [0.0] * (7 - len(params))
        self._drain()
        self.m.mav.command_long_send(*self.target, command, 0, *p)
        acked = False
        sent_s = time.monotonic()
        deadline = sent_s + timeout_s
        while time.monotonic() < deadline:
            if not acked and time.monotonic() - sent_s >= RESEND_S:
                self.m.mav.command_long_send(*self.target, command, 1, *p)
                sent_s = time.monotonic()
            ack = self.m.recv_match(type=["COMMAND_ACK", "STATUSTEXT"], blocking=True,
                                    timeout=0.2)
            if ack is not None and ack.get_type() == "STATUSTEXT":
                self.keep_text(ack)
                continue
            if ack is None or ack.command != command:
                continue
            acked = True
            if final and ack.result == mavutil.mavlink.MAV_RESULT_IN_PROGRESS:
                continue
            if ack.result != mavutil.mavlink.MAV_RESULT_ACCEPTED:
                self._collect_texts(TEXT_AFTER_ACK_S)  # the reason follows the ack
            return ack
        raise AssertionError(f"no final ack for command {command} in {timeout_s} s")

    def _collect_texts(self, duration_s: float) -> None:
        deadline = time.monotonic() + duration_s
        while time.monotonic() < deadline:
            msg = self.m.recv_match(type="STATUSTEXT", blocking=True,
                                    timeout=max(deadline - time.monotonic(), 0.01))
            if msg is not None:
                self.keep_text(msg)

    def poll_texts(self) -> None:
        """Keep the STATUSTEXTs already received (non-blocking; other messages read on the
        way are dropped, as ``recv_match`` does)."""
        self._drain()

    def _drain(self) -> None:
        """Read what is already buffered (bounded: not what keeps arriving), keeping the
        STATUSTEXTs in ``texts`` and dropping the rest."""
        for _ in range(10_000):
            msg = self.m.recv_match(blocking=False)
            if msg is None:
                return
            if msg.get_type() == "STATUSTEXT":
                self.keep_text(msg)

    def keep_text(self, msg) -> None:
        """A long STATUSTEXT comes in chunks (MAVLink 2): keep the joined text."""
        self.texts.extend(text_of(m.text) for m in self._assembler.feed(msg, time.monotonic()))

    def set_param(self, name: str, value: float, timeout_s: float = 5.0) -> float:
        """PARAM_SET; returns the value of the first PARAM_VALUE for ``name`` after it."""
        self._drain_param_values()
        self.m.mav.param_set_send(*self.target, name.encode(), float(value),
                                  mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        return self._param_value(name, timeout_s)

    def get_param(self, name: str, timeout_s: float = 5.0) -> float:
        self._drain_param_values()
        self.m.mav.param_request_read_send(*self.target, name.encode(), -1)
        return self._param_value(name, timeout_s)

    def _drain_param_values(self) -> None:
        """Drop the PARAM_VALUEs already received (echoes of earlier changes, which the
        autopilot broadcasts to every link), so the next one read answers the next
        request; STATUSTEXTs met on the way are kept in ``texts``."""
        self._drain()

    def _param_value(self, name: str, timeout_s: float) -> float:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msg = self.m.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
            if msg is not None and msg.param_id == name:
                return float(msg.param_value)
        raise AssertionError(f"no PARAM_VALUE for {name}")

    def close(self) -> None:
        self.m.close()


class Services:
    """Plant + autopilot processes wired over zenoh on a free loopback port."""

    def __init__(self, log_dir: Path, state_dir: Path, instance: int, *,
                 plant_args: tuple[str, ...] = (), autopilot_args: tuple[str, ...] = ()):
        self.endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
        """The plant listens here; the autopilot connects."""
        self.autopilot_endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
        """The autopilot listens here (peers do not route for each other)."""
        self.log_dir, self.state_dir, self.instance = log_dir, state_dir, instance
        self.plant_args, self.autopilot_args = plant_args, autopilot_args
        self.plant: Process | None = None
        self.autopilot: Process | None = None

    def start_plant(self) -> Process:
        self.plant = Process("plant", ["-m", "plant_sim", "run", "--listen", self.endpoint,
                                       *self.plant_args], self.log_dir)
        return self.plant

    def start_autopilot(self) -> Process:
        self.autopilot = Process(
            "autopilot", ["-m", "autopilot", "run", "--connect", self.endpoint,
                          "--listen", self.autopilot_endpoint,
                          "--state-dir", str(self.state_dir), "--instance",
                          str(self.instance), *self.autopilot_args], self.log_dir)
        return self.autopilot

    @property
    def endpoints(self) -> tuple[str, str]:
        return (self.endpoint, self.autopilot_endpoint)

    def stop(self) -> None:
        for p in (self.autopilot, self.plant):
            if p is not None:
                p.stop()


@contextmanager
def flying_system(log_dir: Path, state_dir: Path, instance: int, *,
                  plant_args: tuple[str, ...] = (), autopilot_args: tuple[str, ...] = (),
                  settle_sim_s: float = 3.0, mode: AutopilotMode = AutopilotMode.HOLD):
    """Plant + autopilot running, an ``Observer`` and a ``Gcs`` attached, the autopilot in
    ``mode`` (HOLD_LEARNED for one that starts with a stored learned gain) and
    ``settle_sim_s`` of simulated flight behind: yields ``(services, observer, gcs)`` and
    stops everything (by PID) afterwards."""
    svc = Services(log_dir, state_dir, instance, plant_args=plant_args,
                   autopilot_args=autopilot_args)
    obs = gcs = None
    try:
        svc.start_plant()
        svc.start_autopilot()
        obs = Observer(svc.endpoints)
        gcs = Gcs(instance)
        wait_for(lambda: obs.status is not None and obs.status.mode == mode,
                 60, f"the autopilot in {mode.name}")
        obs.wait_sim_time(settle_sim_s, 60)
        yield svc, obs, gcs
    finally:
        for c in (gcs, obs):
            if c is not None:
                c.close()
        svc.stop()


def learn_over_mavlink(m, timeout_s: float) -> tuple[int, float, float]:
    """One learning run over MAVLink (asked again while "not steady"): (result, start,
    end) in wall time of the run itself."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m.mav.command_long_send(m.target_system, m.target_component,
                                mavutil.mavlink.MAV_CMD_USER_1, 0, 1, 0, 0, 0, 0, 0, 0)
        first = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        if first is None or first.result == mavutil.mavlink.MAV_RESULT_DENIED:
            time.sleep(2.0)  # not steady yet
            continue
        start = time.monotonic()
        while time.monotonic() < deadline:
            ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=1)
            if ack is not None and ack.result != mavutil.mavlink.MAV_RESULT_IN_PROGRESS:
                return ack.result, start, time.monotonic()
    raise RuntimeError(f"no learning run finished in {timeout_s} s")


def process_alive(pid: int) -> bool:
    """``pid`` exists and is not a zombie (``/proc``)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, IndexError):
        return False
