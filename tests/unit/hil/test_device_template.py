"""The device-bridge template keeps the plant's real-time rules (in-memory bus, fake clock)."""

from __future__ import annotations

import math

import pytest

from hfa_bus import (
    ActuatorCommand,
    Keys,
    MeasurementMode,
    MemoryNetwork,
    PlantStatus,
    Sensors,
    WatchdogState,
    decode,
    encode,
)
from hfa_bus.conformance import ConformanceMonitor
from hfa_bus.hil.device_template import BridgeConfig, BridgeCore, DeviceBridge, LagDevice
from tests.unit.hil.test_recording_and_replay import FakeClock

KEYS = Keys("bench1")


def command(step: int, thrust: float = 40.0) -> ActuatorCommand:
    return ActuatorCommand(step=step, time_ns=0, thrust_n=thrust, delta_ac_rad=0.0,
                           delta_ao_rad=0.0, delta_ec_rad=0.03, delta_eo_rad=0.0)


def test_core_rejects_non_finite_and_future_commands_and_trips_the_watchdog_once():
    core = BridgeCore(BridgeConfig(vehicle="bench1"))
    assert not core.accept(command(0, math.nan))
    assert not core.accept(command(5))
    assert not core.look(1.0) and not core.watchdog_tripped()  # armed by the first command
    assert core.accept(command(0)) and core.watchdog is WatchdogState.COMMANDED
    period_s = 1.0 / core.config.sensor_hz
    for k in range(1, 16):  # 0.15 s unanswered, a look every period
        assert not core.look(1.0 + k * period_s) and not core.watchdog_tripped()
    assert core.look(1.5) and not core.watchdog_tripped()  # the bridge's own 0.35 s pause
    looks = 0  # 0.16 s counted: four or five more periods to the 0.2 s watchdog
    while not core.watchdog_tripped() and looks < 10:
        looks += 1
        assert not core.look(1.5 + looks * period_s)
    assert looks in (4, 5) and core.watchdog is WatchdogState.HOLDING_TRIM
    assert not core.look(1.6) and not core.watchdog_tripped()  # once
    st = core.status(decoder_drops=3)
    assert (st.commands_applied, st.commands_dropped, st.command_timeouts) == (1, 5, 1)


def test_output_only_sensors_keep_airspeed_and_actuators_and_blank_the_rest():
    core = BridgeCore(BridgeConfig(vehicle="bench1", measurement=MeasurementMode.OUTPUT_ONLY))
    s = core.sensors(LagDevice().read())
    assert s.airspeed_m_s == 20.7 and s.thrust_n == pytest.approx(30.0)
    assert math.isnan(s.alpha_rad) and math.isnan(s.d_q_rad_s2)
    assert int(s.valid_mask) == 1


def test_lag_device_moves_a_fraction_dt_over_tau_toward_the_command():
    dev = LagDevice(dt_s=0.01, tau_s=0.05)
    dev.write(command(0, thrust=40.0))
    r = dev.read()
    assert r["thrust_n"] == pytest.approx(30.0 + 10.0 * 0.2, abs=1e-12)
    assert r["d_thrust_n_s"] == pytest.approx(10.0 / 0.05, abs=1e-9)


def test_bridge_passes_the_conformance_rules_and_applies_commands():
    net, clock = MemoryNetwork(), FakeClock()
    dev_bus, tool = net.bus(), net.bus()
    mon = ConformanceMonitor(KEYS)
    tool.subscribe(KEYS.sensors, lambda _k, p: mon.on_sensors(clock(), p))
    tool.subscribe(KEYS.plant_status, lambda _k, p: mon.on_status(clock(), p))
    tool.watch_liveliness(KEYS.alive_plant, lambda _k, a: mon.on_liveliness(clock(), a))
    last = []

    def answer(_key, payload):  # an autopilot answering every step with 45 N
        s = decode(payload, Sensors)
        last.append(s)
        tool.publish(KEYS.actuator_cmd, encode(command(s.step, thrust=45.0)))

    tool.subscribe(KEYS.sensors, answer)
    device = LagDevice()
    bridge = DeviceBridge(dev_bus, BridgeConfig(vehicle="bench1"), device, clock=clock,
                          sleep=clock.sleep)
    bridge.run(max_steps=150)
    report = mon.report(clock(), 1.5)
    assert report.passed, report.text()
    assert device.target["thrust_n"] == 45.0 and bridge.core.watchdog is WatchdogState.COMMANDED
    assert last[-1].thrust_n == pytest.approx(45.0, abs=1e-6)  # the lag has converged
    assert last[0].step == 0 and last[-1].step == 149
    assert last[-1].time_ns == 149 * 10_000_000


def test_bridge_holds_trim_and_reports_it_when_commands_stop():
    net, clock = MemoryNetwork(), FakeClock()
    dev_bus, tool = net.bus(), net.bus()
    statuses = []
    tool.subscribe(KEYS.plant_status, lambda _k, p: statuses.append(decode(p, PlantStatus)))
    device = LagDevice()
    bridge = DeviceBridge(dev_bus, BridgeConfig(vehicle="bench1"), device, clock=clock,
                          sleep=clock.sleep)
    tool.publish(KEYS.actuator_cmd, encode(command(0, thrust=45.0)))
    bridge.run(max_steps=40)  # 0.4 s with no further command: the 0.2 s watchdog trips
    assert device.target == LagDevice.TRIM
    assert statuses[-1].watchdog is WatchdogState.HOLDING_TRIM
    assert statuses[-1].command_timeouts == 1


def test_bridge_config_is_validated():
    with pytest.raises(ValueError):
        BridgeConfig(vehicle="Bad Name")
    with pytest.raises(ValueError):
        BridgeConfig(sensor_hz=0.0)
