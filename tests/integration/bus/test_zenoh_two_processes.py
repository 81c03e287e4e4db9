"""Two real processes over zenoh on loopback: pub/sub round trip and liveliness on crash."""

from __future__ import annotations

import os
import queue
import signal
import struct
import time

import pytest

from hfa_bus import (
    FULL_STATE_VALID,
    ActuatorCommand,
    Keys,
    MeasurementMode,
    MessageQueue,
    Sensors,
    ZenohBus,
    ZenohConfig,
    encode,
    publish_message,
)
from hfa_bus.messages import spec
from tests.integration.bus.conftest import free_port
from tests.integration.bus.echo_peer import answer

pytestmark = pytest.mark.integration
VEHICLE = "itest"
K = Keys(VEHICLE)


def sensors(step: int) -> Sensors:
    values = {f.name: 0.001 * step + 0.01 * i for i, f in enumerate(spec(Sensors).body)
              if f.is_float}
    values["airspeed_m_s"] = float("nan") if step % 7 == 3 else 20.7 + 0.001 * step
    return Sensors(step=step, time_ns=step * 10_000_000,
                   measurement_mode=MeasurementMode.FULL_STATE, valid_mask=FULL_STATE_VALID,
                   **values)


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


def start_pair(spawn):
    """This process listens (peer); the echo peer connects. Returns (bus, child, events)."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    bus = ZenohBus.open(ZenohConfig(listen=(endpoint,)))
    events: queue.SimpleQueue[tuple[str, bool, float]] = queue.SimpleQueue()
    bus.watch_liveliness(K.alive_any, lambda k, alive: events.put((k, alive, time.monotonic())))
    child = spawn(["-m", "tests.integration.bus.echo_peer", "--vehicle", VEHICLE,
                   "--connect", endpoint])
    assert child.wait_line(20.0) == "ready"
    key, alive, _ = events.get(timeout=10.0)
    assert (key, alive) == (K.alive_autopilot, True)
    return bus, child, events


def wait_gone(events, timeout_s: float) -> float:
    """Time (monotonic) at which the autopilot token was reported gone."""
    key, alive, t = events.get(timeout=timeout_s)
    assert (key, alive) == (K.alive_autopilot, False)
    return t


def test_sensors_round_trip_through_a_second_process_and_liveliness_drops_on_sigkill(spawn):
    bus, child, events = start_pair(spawn)
    try:
        with MessageQueue(bus, K.actuator_cmd, ActuatorCommand) as commands:
            for step in range(50):  # lockstep: one command per sensor message
                sent = sensors(step)
                publish_message(bus, K, sent)
                cmd = commands.get(timeout=5.0)
                assert cmd is not None, f"no answer for step {step}"
                assert cmd.step == step and cmd.time_ns == sent.time_ns
                assert bits(cmd.thrust_n) == bits(sent.airspeed_m_s)  # NaN included
                assert encode(cmd) == encode(answer(sent))
            assert commands.drops.total == 0
        t_kill = time.monotonic()
        os.kill(child.proc.pid, signal.SIGKILL)
        gone_after = wait_gone(events, timeout_s=5.0) - t_kill
        assert gone_after < 2.0, f"liveliness DELETE took {gone_after:.3f} s"
    finally:
        bus.close()


def test_a_frozen_peer_is_declared_gone_after_the_short_lease(spawn):
    bus, child, events = start_pair(spawn)
    try:
        t_stop = time.monotonic()
        os.kill(child.proc.pid, signal.SIGSTOP)
        gone_after = wait_gone(events, timeout_s=8.0) - t_stop
        # lease 1000 ms: zenoh's default of 10 s would fail this bound
        assert 0.3 < gone_after < 4.0, f"frozen peer noticed after {gone_after:.3f} s"
    finally:
        os.kill(child.proc.pid, signal.SIGKILL)
        bus.close()
