"""The in-memory bus: deterministic delivery, liveliness, callback isolation, typed helpers."""

from __future__ import annotations

import logging
import math

import pytest

from hfa_bus import (
    ActuatorCommand,
    DecodeReason,
    DropCounter,
    Keys,
    MemoryNetwork,
    MessageQueue,
    PolledMessages,
    encode,
    publish_message,
    subscribe_messages,
)

K = Keys("vfa1")


def command(step: int) -> ActuatorCommand:
    return ActuatorCommand(step=step, time_ns=step * 10_000_000, thrust_n=176.6,
                           delta_ac_rad=0.0, delta_ao_rad=0.01, delta_ec_rad=0.0,
                           delta_eo_rad=-0.05)


def test_synchronous_delivery_reaches_every_matching_subscriber_in_order():
    net = MemoryNetwork()
    a, b = net.bus(), net.bus()
    got: list[tuple[str, str, bytes]] = []
    b.subscribe(K.sensors, lambda k, p: got.append(("exact", k, p)))
    b.subscribe("hfa/vfa1/@v1/*", lambda k, p: got.append(("wild", k, p)))
    a.publish(K.sensors, b"one")
    a.publish(K.plant_status, b"two")
    assert got == [("exact", K.sensors, b"one"), ("wild", K.sensors, b"one"),
                   ("wild", K.plant_status, b"two")]


def test_queued_delivery_waits_for_pump_and_keeps_fifo_order():
    net = MemoryNetwork(queued=True)
    a, b = net.bus(), net.bus()
    got: list[bytes] = []
    b.subscribe(K.sensors, lambda k, p: got.append(p))
    for i in range(3):
        a.publish(K.sensors, bytes([i]))
    assert got == [] and net.pending == 3
    assert net.pump(max_deliveries=2) == 2
    assert got == [b"\0", b"\1"]
    assert net.pump() == 1 and got[-1] == b"\2" and net.pending == 0


def test_closed_subscription_receives_nothing_even_if_already_queued():
    net = MemoryNetwork(queued=True)
    a, b = net.bus(), net.bus()
    got: list[bytes] = []
    sub = b.subscribe(K.sensors, lambda k, p: got.append(p))
    a.publish(K.sensors, b"x")
    sub.close()
    sub.close()  # idempotent
    net.pump()
    assert got == []


def test_liveliness_reports_current_tokens_then_changes():
    net = MemoryNetwork()
    plant, autopilot = net.bus(), net.bus()
    plant.declare_liveliness(K.alive_plant)
    seen: list[tuple[str, bool]] = []
    autopilot.watch_liveliness(K.alive_any, lambda k, alive: seen.append((k, alive)))
    assert seen == [(K.alive_plant, True)]
    tool = net.bus()
    token = tool.declare_liveliness(K.alive("gcs"))
    token.close()
    plant.close()  # a crashed or stopped participant loses its tokens
    assert seen[1:] == [(K.alive("gcs"), True), (K.alive("gcs"), False),
                        (K.alive_plant, False)]
    assert net.alive_tokens() == []


def test_a_raising_callback_is_counted_and_does_not_stop_other_subscribers(caplog):
    net = MemoryNetwork()
    a, b = net.bus(), net.bus()
    got: list[bytes] = []

    def boom(_k, _p):
        raise RuntimeError("subscriber bug")

    b.subscribe(K.sensors, boom)
    b.subscribe(K.sensors, lambda k, p: got.append(p))
    with caplog.at_level(logging.ERROR, logger="hfa_bus"):
        a.publish(K.sensors, b"x")
    assert got == [b"x"]
    assert b.callback_errors == 1
    assert "subscriber bug" in caplog.text


def test_publish_on_closed_bus_raises():
    bus = MemoryNetwork().bus()
    bus.close()
    with pytest.raises(RuntimeError, match="closed"):
        bus.publish(K.sensors, b"")


def test_subscribe_messages_decodes_and_drops_bad_payloads():
    net = MemoryNetwork()
    ap, plant = net.bus(), net.bus()
    drops = DropCounter("cmd", logger=logging.getLogger("test.quiet"))
    got: list[ActuatorCommand] = []
    subscribe_messages(plant, K.actuator_cmd, ActuatorCommand, got.append, drops)
    publish_message(ap, K, command(3))
    ap.publish(K.actuator_cmd, b"garbage that is long enough to have a header...")
    ap.publish(K.actuator_cmd, encode(command(4))[:-1])
    assert [c.step for c in got] == [3]
    assert drops.counts[DecodeReason.BAD_MAGIC] == 1
    assert drops.counts[DecodeReason.BAD_LENGTH] == 1


def test_message_queue_returns_messages_in_order_and_none_on_timeout():
    net = MemoryNetwork()
    ap, plant = net.bus(), net.bus()
    with MessageQueue(plant, K.actuator_cmd, ActuatorCommand) as q:
        assert q.get(timeout=0) is None
        for step in (1, 2, 3):
            publish_message(ap, K, command(step))
        assert q.get(timeout=0).step == 1
        assert q.latest().step == 3
        assert q.drain() == []
        publish_message(ap, K, command(9))
        assert [c.step for c in q.drain()] == [9]
    publish_message(ap, K, command(10))  # after close: nothing queued
    assert q.get(timeout=0) is None


@pytest.mark.parametrize("pattern", ["a/$*", "", "a//b"])
def test_unsupported_patterns_are_refused_at_subscription(pattern):
    bus = MemoryNetwork().bus()
    with pytest.raises(ValueError, match="unsupported key expression"):
        bus.subscribe(pattern, lambda k, p: None)
    with pytest.raises(ValueError, match="unsupported key expression"):
        bus.watch_liveliness(pattern, lambda k, a: None)


def test_has_subscribers_follows_subscriptions_and_wildcards():
    net = MemoryNetwork()
    pub, sub = net.bus(), net.bus()
    assert not pub.has_subscribers(K.ground_truth)
    h = sub.subscribe(K.prefix + "/*", lambda _k, _p: None)  # @v1 chunks match no "**"
    assert pub.has_subscribers(K.ground_truth)
    h.close()
    assert not pub.has_subscribers(K.ground_truth)


def test_the_plant_builds_ground_truth_only_while_somebody_listens():
    from hfa_bus import GroundTruth, SyncMode
    from plant_sim.core import PlantConfig
    from plant_sim.service import TRUTH_CHECK_PERIOD_S, PlantService

    net = MemoryNetwork()
    now = [0.0]
    plant = PlantService(net.bus(), PlantConfig(sync=SyncMode.REALTIME, speed_factor=1000.0),
                         clock=lambda: now[0], sleep=lambda s: now.__setitem__(0, now[0] + s))
    plant.run(max_steps=3)
    truths = MessageQueue(net.bus(), K.ground_truth, GroundTruth)
    now[0] += TRUTH_CHECK_PERIOD_S
    plant.run(max_steps=3)
    got = truths.drain()
    assert len(got) == 3 and got[-1].step == plant.core.step
    plant.close()


def test_polled_messages_come_decoded_oldest_first_with_bad_payloads_counted():
    net = MemoryNetwork()
    bus = net.bus()
    drops = DropCounter(K.actuator_cmd)
    polled = PolledMessages(net.bus(), K.actuator_cmd, ActuatorCommand, drops, capacity=3)
    assert polled.drain() == []
    publish_message(bus, K, command(1))
    bus.publish(K.actuator_cmd, b"not a message")
    publish_message(bus, K, command(2))
    assert [m.step for m in polled.drain()] == [1, 2] and drops.total == 1
    for step in range(3, 8):  # five where three are kept: the oldest go
        publish_message(bus, K, command(step))
    assert [m.step for m in polled.drain()] == [5, 6, 7]
    polled.close()
    publish_message(bus, K, command(8))
    assert polled.drain() == []


def test_the_real_time_watchdog_arms_with_the_first_command(caplog):
    """A real-time plant that starts before its autopilot answers holds trim as
    NO_COMMAND_YET and trips nothing (it logged a trip 0.2 s after starting, and a fresh
    emulator's log showed "holding trim" whenever its plant won the race); once commanded,
    0.2 s without a command trips the watchdog, once; a paused plant, and a plant that the
    machine stopped, are owed nothing for that time."""
    from hfa_bus import SimAction, SimControl, SyncMode, WatchdogState
    from plant_sim.core import PlantConfig
    from plant_sim.service import PlantService

    net = MemoryNetwork()
    now = [0.0]
    plant = PlantService(net.bus(), PlantConfig(sync=SyncMode.REALTIME),
                         clock=lambda: now[0], sleep=lambda s: now.__setitem__(0, now[0] + s))
    plant.run(max_steps=50)  # 0.5 s of wall time with nobody answering
    assert plant.core.watchdog is WatchdogState.NO_COMMAND_YET
    assert plant.core.command_timeouts == 0
    publish_message(net.bus(), K, command(plant.core.step))
    plant.run(max_steps=1)
    assert plant.core.watchdog is WatchdogState.COMMANDED
    plant.run(max_steps=19)  # 0.19 s of silence: within the watchdog
    assert plant.core.watchdog is WatchdogState.COMMANDED
    plant.run(max_steps=30)
    assert plant.core.watchdog is WatchdogState.HOLDING_TRIM
    assert plant.core.command_timeouts == 1

    def control(action: SimAction) -> None:
        publish_message(net.bus(), K, SimControl(step=0, time_ns=0, action=action, reserved=0,
                                                 eta_rad=math.nan, speed_factor=math.nan))

    resume_at = [now[0] + 0.5]

    def sleep(s: float) -> None:  # a GCS resumes the plant after 0.5 s of pause
        now[0] += s
        if now[0] >= resume_at[0]:
            resume_at[0] = math.inf
            control(SimAction.RESUME)

    plant.sleep = sleep
    publish_message(net.bus(), K, command(plant.core.step))
    control(SimAction.PAUSE)
    paused_at = now[0]
    plant.run(max_steps=10)  # 0.5 s paused (no sensors go out, so no answer is owed), then 10
    assert now[0] - paused_at >= 0.5 and not plant.core.paused
    assert plant.core.watchdog is WatchdogState.COMMANDED
    assert plant.core.command_timeouts == 1

    stalled = [False]

    def sleep_once_stalled(s: float) -> None:  # the machine stops the plant for 0.3 s
        now[0] += s if stalled[0] else s + 0.3
        stalled[0] = True

    publish_message(net.bus(), K, command(plant.core.step))
    plant.sleep = sleep_once_stalled
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="plant_sim.service"):
        plant.run(max_steps=10)  # the plant's own 0.3 s is not the autopilot's silence
    assert plant.core.watchdog is WatchdogState.COMMANDED
    assert plant.core.command_timeouts == 1
    assert "plant loop paused 0.3" in caplog.text and "holding trim" not in caplog.text
    plant.close()
