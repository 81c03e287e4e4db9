"""Issue 12, item 4 (bus): 100,000 malformed payloads on every key of a flying system (plant
and autopilot processes on zenoh, real time) are counted and dropped by whoever listens, and
nothing is applied: the plant is not reset, paused or sped up, its commands keep coming
from the autopilot, and the autopilot keeps its mode, setpoint and gain.

The payloads (``bus_fuzz``) are all refused by the codec by construction: noise, truncated,
lengthened, wrong magic, major version, type id or message type, and enum values out of
range, in equal shares. The services' counts come from the summary they log when stopped;
a consumer of every key in the test counts too.
"""

from __future__ import annotations

import re
import time

import pytest
import zenoh

from hfa_bus import (
    AutopilotMode,
    DropCounter,
    Keys,
    WatchdogState,
    ZenohBus,
    ZenohConfig,
    subscribe_messages,
)
from hfa_bus.messages import all_specs
from hfa_harness.system import Observer, Services, free_tcp_port, wait_for

from .bus_fuzz import malformed

pytestmark = [pytest.mark.integration, pytest.mark.timeout(420)]
INSTANCE = 182  # no port shared with any other test instance (N+1, N+10, N+11, N+29/30/40)
N = 50_000
MAX_RATE_HZ = 10_000.0
"""The fuzzer's pace, all keys together (400,000 payloads: 40 s). At 20,000/s (in bursts of
1000) CI once saw the plant's watchdog trip mid-fuzz: the fuzzer, the consumer and both
services' decoders starved the autopilot's loop of the two cores."""
PACE_EVERY = 100
"""Payloads between two looks at the clock (bursts of 1000 flooded the decoders)."""
KEYS = Keys("vfa1")
SUMMARY = re.compile(r"bus payloads (\S+): (\d+) accepted, (\d+) rejected")


def _summaries(log: str) -> dict[str, tuple[int, int]]:
    return {m[1]: (int(m[2]), int(m[3])) for m in SUMMARY.finditer(log)}


def test_malformed_payloads_on_every_key_are_counted_dropped_and_change_nothing(tmp_path):
    # Algorithm 2: its filters take every SensorBurst, so the autopilot reads that key all
    # the time (on Algorithm 1 it subscribes to bursts only while learning).
    svc = Services(tmp_path, tmp_path / "state", INSTANCE, plant_args=("--sync", "realtime"),
                   autopilot_args=("--algorithm", "2"))
    obs = fuzz = consumer = None
    counters = {s.cls: DropCounter(KEYS.topic(s.cls), log_interval_s=60.0) for s in all_specs()}
    try:
        svc.start_plant()
        svc.start_autopilot()
        obs = Observer(svc.endpoints)
        wait_for(lambda: obs.status is not None and obs.status.mode == AutopilotMode.HOLD,
                 60, "the autopilot in HOLD")
        obs.wait_sim_time(3.0, 60)
        # A consumer of every key, as a recorder or a ground tool would be (zenoh peers do
        # not route for each other: the fuzzer connects to it directly).
        consumer_ep = f"tcp/127.0.0.1:{free_tcp_port()}"
        consumer = ZenohBus.open(ZenohConfig(listen=(consumer_ep,)))
        subs = [subscribe_messages(consumer, KEYS.topic(cls), cls, lambda _m: None, drops)
                for cls, drops in counters.items()]
        payloads = {cls: malformed(cls, N, seed=i) for i, cls in enumerate(counters)}
        fuzz = ZenohBus.open(ZenohConfig(connect=(*svc.endpoints, consumer_ep)))
        wait_for(lambda: fuzz.has_subscribers(KEYS.actuator_cmd)
                 and fuzz.has_subscribers(KEYS.sensors), 10, "the fuzzer connected")
        time.sleep(0.5)
        before_status, before_plant = obs.status, obs.plant
        # What the services log from here on is the fuzz's (start-up is not under test
        # here: once in CI the plant's watchdog tripped 0.2 s after it started, before the
        # autopilot's first commands had settled, with the machine busy).
        logs_from = (len(svc.plant.log()), len(svc.autopilot.log()))
        t_sim0 = obs.sim_time()
        # Reliable and blocking (none lost, the receivers set the pace) but not express: the
        # services' publishers send each message at once, which took 92 s for these 700,000;
        # batched they go out several times faster.
        pubs = {cls: fuzz.session.declare_publisher(
            KEYS.topic(cls), congestion_control=zenoh.CongestionControl.BLOCK,
            reliability=zenoh.Reliability.RELIABLE, express=False) for cls in payloads}
        # Paced at MAX_RATE_HZ in all: unpaced (45,000/s) the fuzzer, the consumer and the
        # services' decoders took both cores, and once the autopilot's commands then came
        # 0.21 s apart (a watchdog trip from starvation, not from anything applied).
        t0 = time.monotonic()
        sent = 0
        for cls, ps in payloads.items():
            put = pubs[cls].put
            for p in ps:
                put(p)
                sent += 1
                if sent % PACE_EVERY == 0:
                    ahead = t0 + sent / MAX_RATE_HZ - time.monotonic()
                    if ahead > 0:
                        time.sleep(ahead)
        took = time.monotonic() - t0
        print(f"\n{N * len(payloads)} malformed payloads on {len(payloads)} keys in "
              f"{took:.1f} s ({N * len(payloads) / took:.0f}/s)")
        try:
            wait_for(lambda: all(c.total >= N for c in counters.values()), 60,
                     "every malformed payload at the consumer")
        except AssertionError as exc:
            raise AssertionError(f"{exc}: {[c.summary() for c in counters.values()]}") from None
        wait_for(lambda: obs.plant.commands_dropped >= before_plant.commands_dropped + N, 30,
                 "the plant counting the malformed commands")
        obs.wait_sim_time(obs.sim_time() + 1.0, 10)  # and still flying a second later

        # -- nothing applied --------------------------------------------------------------
        assert svc.plant.proc.poll() is None and svc.autopilot.proc.poll() is None
        plant, status = obs.plant, obs.status
        assert plant.commands_dropped == before_plant.commands_dropped + N
        assert (plant.paused, plant.speed_factor, plant.eta0_rad) == (
            0, 1.0, before_plant.eta0_rad)
        assert plant.watchdog == WatchdogState.COMMANDED
        assert plant.command_timeouts == before_plant.command_timeouts  # no trip meanwhile
        assert plant.step > before_plant.step
        assert (status.mode, status.airspeed_setpoint_m_s, status.gain_updates) == (
            before_status.mode, before_status.airspeed_setpoint_m_s, before_status.gain_updates)
        speeds = [v for _t, v in obs.window(t_sim0, obs.sim_time())]
        assert speeds and max(abs(v - 68.0) for v in speeds) < 0.5, (min(speeds), max(speeds))
        for cls, drops in counters.items():
            assert drops.total == N, (cls.__name__, drops.summary())
        for sub in subs:
            sub.close()
        # The fuzz's log ends here, both services still flying. What follows is the stop: the
        # autopilot goes first, and on a busy machine the plant can then miss commands for
        # 0.2 s and hold its trim before its own SIGTERM comes (its watchdog doing its job; CI
        # met that once), which is not the fuzz's doing.
        logs_to = (len(svc.plant.log()), len(svc.autopilot.log()))
    finally:
        for c in (fuzz, consumer, obs):
            if c is not None:
                c.close()
        svc.stop()  # SIGTERM: a clean stop, whose summary gives the services' own counts

    plant_log, pilot_log = svc.plant.log(), svc.autopilot.log()
    counted = {**_summaries(plant_log), **_summaries(pilot_log)}
    print("counted by the services (accepted, rejected):", counted)
    for key in (KEYS.actuator_cmd, KEYS.sim_control, KEYS.sensors, KEYS.sensor_burst):
        assert key in counted and counted[key][1] == N, (key, counted.get(key))
    assert counted[KEYS.sim_control][0] == 0  # not one control request got through
    plant_fuzz = plant_log[logs_from[0]:logs_to[0]]
    pilot_fuzz = pilot_log[logs_from[1]:logs_to[1]]
    assert "reset to the trim" not in plant_fuzz and "holding trim" not in plant_fuzz
    assert "failsafe" not in pilot_fuzz and "Traceback" not in plant_log + pilot_log
