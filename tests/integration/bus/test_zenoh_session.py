"""One real zenoh session (no endpoints): local delivery, callback isolation, handles."""

from __future__ import annotations

import logging
import os
import queue
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hfa_bus import DecodeReason, Delivery, Keys, PlantStatus, ZenohBus, ZenohConfig, encode
from hfa_bus.channel import MessageQueue, publish_message
from hfa_bus.messages import PlantModel, SyncMode, WatchdogState

pytestmark = pytest.mark.integration
K = Keys("local")


def status(step: int) -> PlantStatus:
    return PlantStatus(step=step, time_ns=0, sync_mode=SyncMode.REALTIME,
                       model=PlantModel.NONLINEAR, watchdog=WatchdogState.HOLDING_TRIM, paused=0,
                       eta0_rad=0.0873, speed_factor=1.0, sensor_period_ns=10_000_000,
                       commands_applied=0, commands_dropped=0, commands_late=0,
                       command_timeouts=1)


def test_raising_callback_is_swallowed_and_counted_while_others_still_receive(caplog):
    with ZenohBus.open(ZenohConfig()) as bus:
        got: queue.SimpleQueue[bytes] = queue.SimpleQueue()

        def boom(_key, _payload):
            raise ValueError("bad subscriber")

        bus.subscribe(K.plant_status, boom)
        bus.subscribe(K.plant_status, lambda k, p: got.put(p))
        with caplog.at_level(logging.ERROR, logger="hfa_bus"):
            for delivery in Delivery:
                bus.publish(K.plant_status, b"x" * 30, delivery=delivery)
                assert got.get(timeout=5.0) == b"x" * 30
            # each subscriber has its own callback thread: give the raising one time to run
            deadline = time.monotonic() + 5.0
            while bus.callback_errors < 2 and time.monotonic() < deadline:
                time.sleep(0.01)
        assert bus.callback_errors == 2
        assert "bad subscriber" in caplog.text


def test_message_queue_over_zenoh_decodes_and_counts_drops():
    with ZenohBus.open(ZenohConfig()) as bus:
        with MessageQueue(bus, K.plant_status, PlantStatus) as q:
            bus.publish(K.plant_status, b"not a message")
            publish_message(bus, K, status(5))
            msg = q.get(timeout=5.0)
            assert msg is not None and encode(msg) == encode(status(5))
            assert q.drops.counts[DecodeReason.TOO_SHORT] == 1


def test_closed_subscription_stops_delivery_and_closing_twice_is_harmless():
    bus = ZenohBus.open(ZenohConfig())
    got: queue.SimpleQueue[bytes] = queue.SimpleQueue()
    sub = bus.subscribe(K.sensors, lambda k, p: got.put(p))
    bus.publish(K.sensors, b"1")
    assert got.get(timeout=5.0) == b"1"
    sub.close()
    sub.close()
    bus.publish(K.sensors, b"2")
    with pytest.raises(queue.Empty):
        got.get(timeout=0.3)
    bus.close()
    bus.close()
    with pytest.raises(RuntimeError, match="closed"):
        bus.publish(K.sensors, b"3")


def test_has_subscribers_reports_the_publishers_matching_status():
    with ZenohBus.open(ZenohConfig()) as bus:
        assert not bus.has_subscribers(K.ground_truth)
        h = bus.subscribe(K.ground_truth, lambda _k, _p: None)
        deadline = time.monotonic() + 5.0
        while not bus.has_subscribers(K.ground_truth) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert bus.has_subscribers(K.ground_truth)
        h.close()
        deadline = time.monotonic() + 5.0
        while bus.has_subscribers(K.ground_truth) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not bus.has_subscribers(K.ground_truth)



_RX_THREADS = """
import os, time
from hfa_harness.system import free_tcp_port
from hfa_bus import ZenohBus, ZenohConfig

def receive_workers():
    tasks = os.listdir("/proc/self/task")
    return sum(open(f"/proc/self/task/{t}/comm").read().startswith("rx-") for t in tasks)

ep = f"tcp/127.0.0.1:{free_tcp_port()}"
a = ZenohBus.open(ZenohConfig(listen=(ep,)))
b = ZenohBus.open(ZenohConfig(connect=(ep,)))
for _ in range(50):  # until the link is up: its receive workers start with it
    if receive_workers():
        break
    time.sleep(0.1)
time.sleep(0.3)
print(receive_workers())
b.close(); a.close()
"""


@pytest.mark.parametrize(("env", "expected"), [(None, 1), ("(rx: (worker_threads: 2))", 2)])
def test_one_receive_worker_unless_zenoh_runtime_says_otherwise(env, expected):
    """Issue 13: the default two receive workers both woke for every message; a session
    has one here, and a ZENOH_RUNTIME given by the user still rules."""
    child_env = {k: v for k, v in os.environ.items() if k != "ZENOH_RUNTIME"}
    if env is not None:
        child_env["ZENOH_RUNTIME"] = env
    out = subprocess.run([sys.executable, "-c", _RX_THREADS], capture_output=True, text=True,
                         timeout=60, env=child_env, cwd=Path(__file__).parents[3], check=True)
    assert int(out.stdout.split()[-1]) == expected, out.stderr[-2000:]


def test_a_polled_subscription_keeps_the_samples_for_drain_and_stops_when_closed():
    with ZenohBus.open(ZenohConfig()) as bus:
        polled = bus.subscribe_polled(K.plant_status, capacity=4)
        assert polled.drain() == []
        for k in range(6):  # two more than it keeps: the oldest go
            bus.publish(K.plant_status, bytes([k]))
        time.sleep(0.3)  # local delivery: long since in the ring
        assert polled.drain() == [bytes([k]) for k in range(2, 6)] and polled.drain() == []
        polled.close()
        bus.publish(K.plant_status, b"late")
        time.sleep(0.2)
        assert polled.drain() == []
