"""Recording format, recorder and replay stub on the in-memory bus (no network, fake clock)."""

from __future__ import annotations

import io
import math

import pytest

from hfa_bus import (
    ActuatorCommand,
    Keys,
    MemoryNetwork,
    SensorBurst,
    Sensors,
    decode,
    encode,
)
from hfa_bus.hil.recorder import Recorder
from hfa_bus.hil.recording import (
    Record,
    RecordingError,
    make_record,
    read_recording,
    write_recording,
)
from hfa_bus.hil.replay import ReplayStub, schedule
from hfa_bus.messages import GroundTruth, spec
from tests.unit.hil.test_conformance import PERIOD_NS, sensors, status

KEYS = Keys("vfa1")


class FakeClock:
    """A wall clock that only moves when slept on."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        self.t += max(dt, 0.0)


def recorded(n: int, dt_ns: int = PERIOD_NS) -> list[Record]:
    out = [make_record(0, type(status()), encode(status()))]
    out += [make_record(i * dt_ns, Sensors, encode(sensors(i))) for i in range(n)]
    return out


def test_records_survive_a_write_read_round_trip_byte_for_byte():
    recs = recorded(5) + [make_record(7, ActuatorCommand, b"garbage")]
    buf = io.BytesIO()
    assert write_recording(buf, recs) == 7  # status + 5 Sensors + 1 command
    back = list(read_recording(io.BytesIO(buf.getvalue())))
    assert back == recs
    assert back[3].time_ns == 2 * PERIOD_NS            # taken from the payload header
    assert back[-1].time_ns == 0 and back[-1].payload == b"garbage"


@pytest.mark.parametrize("mangle, message", [
    (lambda b: b"XXXX" + b[4:], "magic"),
    (lambda b: b[:4] + b"\x09\x00" + b[6:], "recording format 9"),
    (lambda b: b[:-3], "truncated payload"),
    (lambda b: b[:8 + 5], "truncated header"),
    (lambda b: b[:3], "no file header"),
])
def test_a_damaged_recording_is_refused_with_a_reason(mangle, message):
    buf = io.BytesIO()
    write_recording(buf, recorded(2))
    with pytest.raises(RecordingError, match=message):
        list(read_recording(io.BytesIO(mangle(buf.getvalue()))))


def test_schedule_starts_at_zero_skips_commands_and_scales_with_speed():
    recs = [make_record(5_000_000_000, ActuatorCommand, b"x")] + [
        make_record(5_000_000_000 + i * PERIOD_NS, Sensors, encode(sensors(i))) for i in range(3)]
    plan = schedule(recs, speed=2.0)
    assert [t for t, _ in plan] == pytest.approx([0.0, 0.005, 0.010], abs=1e-12)
    assert all(r.topic is Sensors for _, r in plan)
    with pytest.raises(ValueError):
        schedule(recs, speed=0.0)


def test_recorder_keeps_payloads_as_heard_with_wall_times():
    net, clock = MemoryNetwork(), FakeClock()
    plant, tool = net.bus(), net.bus()
    rec = Recorder(tool, KEYS, clock=clock)
    for i in range(3):
        clock.sleep(0.01)
        plant.publish(KEYS.sensors, encode(sensors(i)))
        plant.publish(KEYS.ground_truth, b"not a message")
    rec.close()
    plant.publish(KEYS.sensors, encode(sensors(9)))  # after close: not recorded
    assert rec.count(Sensors) == 3 and rec.count(GroundTruth) == 2 + 1
    assert [r.wall_ns for r in rec.records if r.topic is Sensors] == [
        10_000_000, 20_000_000, 30_000_000]


class Answerer:
    """A fake autopilot: answers each Sensors with a command echoing its step."""

    def __init__(self, bus, skip=()):
        self.bus, self.skip = bus, set(skip)
        bus.subscribe(KEYS.sensors, self.on_sensors)

    def on_sensors(self, _key, payload):
        s = decode(payload, Sensors)
        if s.step in self.skip:
            return
        cmd = ActuatorCommand(step=s.step, time_ns=s.time_ns, thrust_n=30.0 + s.step,
                              delta_ac_rad=0.0, delta_ao_rad=0.0, delta_ec_rad=0.01,
                              delta_eo_rad=0.0)
        self.bus.publish(KEYS.actuator_cmd, encode(cmd))


def test_real_time_replay_publishes_on_schedule_and_records_the_commands():
    net, clock = MemoryNetwork(), FakeClock()
    stub_bus, ap_bus = net.bus(), net.bus()
    Answerer(ap_bus)
    seen = []
    ap_bus.subscribe(KEYS.sensors, lambda _k, p: seen.append((clock(), decode(p).step)))
    alive = []
    ap_bus.watch_liveliness(KEYS.alive_plant, lambda _k, a: alive.append(a))
    stub = ReplayStub(stub_bus, KEYS, recorded(4, dt_ns=20_000_000), clock=clock,
                      sleep=clock.sleep)
    result = stub.run()
    assert alive == [True]
    assert [s for _, s in seen] == [0, 1, 2, 3]
    assert [t - seen[0][0] for t, _ in seen] == pytest.approx([0.0, 0.02, 0.04, 0.06])
    assert result.sensors_published == 4 and result.commands == 4
    thrusts = [decode(r.payload, ActuatorCommand).thrust_n for r in stub.commands]
    assert thrusts == [30.0, 31.0, 32.0, 33.0]
    stub.close()
    assert alive == [True, False]


def test_lockstep_replay_counts_only_the_sensors_answered_in_time():
    net, clock = MemoryNetwork(), FakeClock()
    stub_bus, ap_bus = net.bus(), net.bus()
    Answerer(ap_bus, skip={2})
    stub = ReplayStub(stub_bus, KEYS, recorded(5), lockstep=True, answer_timeout_s=0.001,
                      clock=clock, sleep=clock.sleep)
    start = clock()
    result = stub.run()
    assert result.answered == 4 and result.commands == 4
    assert math.isclose(clock() - start, 0.0)  # lockstep ignores the recorded wall times


def test_bad_command_payloads_are_recorded_and_counted_as_rejected():
    net, clock = MemoryNetwork(), FakeClock()
    stub_bus, ap_bus = net.bus(), net.bus()
    stub = ReplayStub(stub_bus, KEYS, recorded(1), clock=clock, sleep=clock.sleep)
    ap_bus.publish(KEYS.actuator_cmd, b"HFA1 nonsense")
    result = stub.run()
    assert result.commands == 1 and result.commands_dropped == 1
    assert stub.commands[0].payload == b"HFA1 nonsense"


def test_replay_waits_for_the_consumer_token_before_publishing():
    net, clock = MemoryNetwork(), FakeClock()
    stub_bus, ap_bus = net.bus(), net.bus()
    stub = ReplayStub(stub_bus, KEYS, recorded(2), clock=clock, sleep=clock.sleep)
    token = ap_bus.declare_liveliness(KEYS.alive_autopilot)
    assert stub.wait_for_peer("autopilot", timeout_s=1.0)
    token.close()
    stub.stop()  # stopped: gives up at once instead of waiting out the timeout
    assert not stub.wait_for_peer("autopilot", timeout_s=60.0)


def burst(step: int) -> bytes:
    """A SensorBurst payload of ``step`` (all sub-samples zero: only the header matters)."""
    fields = {f.name: 0 for f in spec(SensorBurst).fields}
    fields.update(step=step, time_ns=step * PERIOD_NS)
    return encode(SensorBurst(**fields))


def test_a_burst_recorded_after_its_sensors_is_replayed_before_them():
    recs = [make_record(0, Sensors, encode(sensors(0))), make_record(1000, SensorBurst, burst(0)),
            make_record(PERIOD_NS, SensorBurst, burst(1)),
            make_record(PERIOD_NS + 10, Sensors, encode(sensors(1)))]
    plan = schedule(recs)
    assert [(r.topic.__name__, decode(r.payload).step) for _, r in plan] == [
        ("SensorBurst", 0), ("Sensors", 0), ("SensorBurst", 1), ("Sensors", 1)]
    dues = [t for t, _ in plan]
    assert dues == sorted(dues) and dues[0] == dues[1] == 0.0
