"""The replay stub drives the autopilot through a learning episode from recorded data.

1. Record: the real-time plant flies with the autopilot; a learning episode is
   started over MAVLink (MAV_CMD_DO_AUTOTUNE_ENABLE) while ``python -m hfa_bus.hil
   record`` records the plant's keys, until the autopilot reports the episode done.
2. Replay: a fresh autopilot (empty state directory) is connected to ``python -m
   hfa_bus.hil replay`` instead of the plant. Learning is started when the
   replayed simulation time reaches the time at which it was started in step 1,
   and the autopilot must go through EXCITATION and SOLVING to APPLIED on the
   recorded data; the replay stub's file of received commands must hold its answers.
"""

from __future__ import annotations

import signal
import socket
import threading
import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from hfa_bus import (
    ActuatorCommand,
    AutopilotStatus,
    Keys,
    LearningPhase,
    Sensors,
    ZenohBus,
    ZenohConfig,
    decode,
    subscribe_messages,
)
from hfa_bus.hil.recording import load_recording
from tests.integration.bus.conftest import free_port

pytestmark = pytest.mark.integration

VEHICLE = "replay1"
EPISODE_DEADLINE_S = 120.0
DONE = (LearningPhase.APPLIED, LearningPhase.REJECTED)


def free_instance() -> int:
    for n in range(60, 100):
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", 5760 + 10 * n))
            except OSError:
                continue
        return n
    raise AssertionError("no free MAVLink instance")


class Watch:
    """The test's own bus view: the latest Sensors sim time and every AutopilotStatus."""

    def __init__(self, endpoint: str) -> None:
        self.bus = ZenohBus.open(ZenohConfig(mode="client", connect=(endpoint,)))
        keys = Keys(VEHICLE)
        self.sim_ns = -1
        self.phases: list[LearningPhase] = []
        self.statuses: list[AutopilotStatus] = []
        self.changed = threading.Event()
        subscribe_messages(self.bus, keys.sensors, Sensors, self._on_sensors)
        subscribe_messages(self.bus, keys.autopilot_status, AutopilotStatus, self._on_status)

    def _on_sensors(self, s: Sensors) -> None:
        self.sim_ns = max(self.sim_ns, s.time_ns)
        self.changed.set()

    def _on_status(self, st: AutopilotStatus) -> None:
        self.statuses.append(st)
        if not self.phases or self.phases[-1] is not st.learning_phase:
            self.phases.append(st.learning_phase)
        self.changed.set()

    def wait(self, what: str, predicate, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not predicate():
            assert time.monotonic() < deadline, f"timed out waiting for {what}; phases " \
                f"{[p.name for p in self.phases]}, sim {self.sim_ns / 1e9:.2f} s"
            self.changed.wait(0.2)
            self.changed.clear()

    def close(self) -> None:
        self.bus.close()


STEADY_WAIT_S = 20.0


def start_learning(port: int) -> None:
    """MAV_CMD_DO_AUTOTUNE_ENABLE(1) over the autopilot's TCP link; must be ACCEPTED."""
    conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255,
                                      source_component=190)
    try:
        hb = conn.wait_heartbeat(timeout=30)
        assert hb is not None, "no heartbeat from the autopilot"
        deadline = time.monotonic() + STEADY_WAIT_S
        texts: list[str] = []  # the autopilot says why it refuses (STATUSTEXT)
        while True:  # refused while the autopilot's steady window (10 s) is not full
            conn.mav.command_long_send(hb.get_srcSystem(), 1,
                                       mavlink.MAV_CMD_DO_AUTOTUNE_ENABLE, 0, 1, 0, 0, 0, 0,
                                       0, 0)
            ack = None
            wait_until = time.monotonic() + 5.0
            while ack is None and time.monotonic() < wait_until:
                m = conn.recv_match(type=["COMMAND_ACK", "STATUSTEXT"], blocking=True,
                                    timeout=max(0.1, wait_until - time.monotonic()))
                if m is not None and m.get_type() == "STATUSTEXT":
                    texts.append(m.text)
                elif m is not None:
                    ack = m
            if (ack is None or ack.result == mavlink.MAV_RESULT_ACCEPTED
                    or time.monotonic() > deadline):
                break
            time.sleep(1.0)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, (ack, texts[-5:])
    finally:
        conn.close()


def autopilot(spawn, endpoint: str, instance: int, state_dir) -> object:
    child = spawn(["-m", "autopilot", "run", "--vehicle", VEHICLE, "--zenoh-mode", "client",
                   "--connect", endpoint,
                   "--instance", str(instance), "--state-dir", str(state_dir)])
    assert "MAVLink" in child.wait_line(60)
    return child


def test_replay_stub_drives_the_autopilot_through_a_learning_episode(spawn, tmp_path):
    recording, commands = tmp_path / "session.hfar", tmp_path / "commands.hfar"
    instance = free_instance()
    tcp_port = 5760 + 10 * instance

    # Everyone is a client of one router, as in docker-compose.yml (peers connected to one
    # another's listener do not forward samples for third parties).
    router_ep = f"tcp/127.0.0.1:{free_port()}"
    router = spawn(["-m", "hfa_bus", "router", "--listen", router_ep])
    assert "listening" in router.wait_line(30)

    # 1. record a learning episode flown on the simulated plant
    plant_ep = replay_ep = router_ep
    plant = spawn(["-m", "plant_sim", "run", "--vehicle", VEHICLE, "--sync", "realtime",
                   "--zenoh-mode", "client", "--connect", plant_ep])
    assert "realtime" in plant.wait_line(60)
    pilot = autopilot(spawn, plant_ep, instance, tmp_path / "state1")
    watch = Watch(plant_ep)
    try:
        watch.wait("the plant's sensors", lambda: watch.sim_ns > 0, 30)
        recorder = spawn(["-m", "hfa_bus.hil", "record", "--vehicle", VEHICLE, "--seconds",
                          str(EPISODE_DEADLINE_S + 30), "--out", str(recording),
                          "--mode", "client", "--connect", plant_ep])
        assert recorder.wait_line(60).startswith("recording the plant of")
        # a full steady window (10 s) in the recording before the episode, and margin: the
        # fresh autopilot of the replay may miss the first samples and must be steady
        # before the recorded excitation begins (after it, it refuses for good)
        time.sleep(15.0)
        start_sim_ns = watch.sim_ns
        start_learning(tcp_port)
        watch.wait("the recorded episode to finish", lambda: watch.phases[-1:] and (
            watch.phases[-1] in DONE), EPISODE_DEADLINE_S)
        first_run = [p.name for p in watch.phases]
        # margin: in the replay the episode starts a little later on the same data (the
        # MAVLink command waits for a 1 Hz heartbeat), so keep recording for a while
        time.sleep(5.0)
        recorder.proc.send_signal(signal.SIGINT)  # the recorder saves on SIGINT
        assert recorder.proc.wait(timeout=30) == 0
        assert "recorded" in recorder.wait_line(5)
    finally:
        watch.close()
    pilot.stop()
    plant.stop()
    records = load_recording(recording)
    assert sum(r.topic is Sensors for r in records) > 500, "recording too short"
    assert "EXCITATION" in first_run, first_run

    # 2. replay it to a fresh autopilot
    replay = spawn(["-m", "hfa_bus.hil", "replay", "--in", str(recording), "--vehicle", VEHICLE,
                    "--mode", "client", "--connect", replay_ep, "--wait-for", "autopilot",
                    "--record-commands", str(commands)])
    assert replay.wait_line(30).startswith("waiting for")
    pilot = autopilot(spawn, replay_ep, instance, tmp_path / "state2")
    watch = Watch(replay_ep)
    try:
        assert replay.wait_line(60).startswith("replaying")
        watch.wait("the replayed time of the first learning start, less the 1 Hz "
                   "heartbeat the command waits for",
                   lambda: watch.sim_ns >= start_sim_ns - 1_000_000_000, 60)
        start_learning(tcp_port)
        watch.wait("the replayed episode to finish", lambda: watch.phases[-1:] and (
            watch.phases[-1] in DONE), EPISODE_DEADLINE_S)
        phases = [p.name for p in watch.phases]
        gain_updates = max(st.gain_updates for st in watch.statuses)
    finally:
        watch.close()
    assert phases[-1] == "APPLIED", (f"replay: {phases} (first run: {first_run})\n"
                                     f"{pilot.log()}")
    assert "EXCITATION" in phases and gain_updates >= 1
    pilot.stop()
    replay.proc.send_signal(signal.SIGINT)
    assert replay.proc.wait(timeout=30) == 0
    answers = [decode(r.payload, ActuatorCommand) for r in load_recording(commands)]
    assert len(answers) > 100 and all(r.topic is ActuatorCommand
                                      for r in load_recording(commands))
