"""The conformance rules on synthetic streams (no network, no clock)."""

from __future__ import annotations

import math
import struct

import pytest

from hfa_bus import (
    FULL_STATE_VALID,
    OUTPUT_ONLY_VALID,
    Keys,
    MeasurementMode,
    PlantModel,
    PlantStatus,
    Sensors,
    SyncMode,
    WatchdogState,
    encode,
)
from hfa_bus.conformance import FAIL, PASS, WARN, CheckLimits, ConformanceMonitor
from hfa_bus.messages import STATE_DERIVATIVE_FIELDS, STATE_FIELDS

KEYS = Keys("vfa1")
PERIOD_NS = 10_000_000  # 100 Hz


def sensors(step: int, **overrides) -> Sensors:
    values = {n: 0.0 for n in STATE_FIELDS + STATE_DERIVATIVE_FIELDS}
    values.update(airspeed_m_s=20.7, thrust_n=30.0, delta_ac_rad=0.0, delta_ao_rad=0.0,
                  delta_ec_rad=0.01, delta_eo_rad=0.0, d_thrust_n_s=0.0, d_delta_ac_rad_s=0.0,
                  d_delta_ao_rad_s=0.0, d_delta_ec_rad_s=0.0, d_delta_eo_rad_s=0.0)
    values.update(step=step, time_ns=step * PERIOD_NS, measurement_mode=MeasurementMode.FULL_STATE,
                  valid_mask=FULL_STATE_VALID)
    values.update(overrides)
    return Sensors(**values)


def status(sync=SyncMode.REALTIME, period_ns=PERIOD_NS, speed=1.0) -> PlantStatus:
    return PlantStatus(step=0, time_ns=0, sync_mode=sync, model=PlantModel.NONLINEAR,
                       watchdog=WatchdogState.COMMANDED, paused=0, eta0_rad=0.0873,
                       speed_factor=speed, sensor_period_ns=period_ns, commands_applied=0,
                       commands_dropped=0, commands_late=0, command_timeouts=0)


def feed(mon: ConformanceMonitor, n: int, dt_s: float, steps=None, payload=None, st=None):
    mon.on_liveliness(0.0, True)
    mon.on_status(0.0, encode(st or status()))
    for i in range(n):
        step = steps[i] if steps is not None else i
        data = payload(step) if payload else encode(sensors(step))
        mon.on_sensors(0.1 + i * dt_s, data)
    return mon.report(0.1 + n * dt_s, n * dt_s)


def by_check(report):
    return {f.check: f for f in report.findings}


def test_a_steady_100_hz_device_passes_every_check():
    report = feed(ConformanceMonitor(KEYS), 200, 0.010)
    assert report.passed, report.text()
    checks = by_check(report)
    assert {c: checks[c].severity for c in ("sensors", "layout", "rate", "jitter", "steps",
                                            "values", "liveliness", "status")} == dict.fromkeys(
        ("sensors", "layout", "rate", "jitter", "steps", "values", "liveliness", "status"), PASS)
    assert report.stats["rate_hz"] == pytest.approx(100.0, rel=1e-9)
    assert report.stats["jitter_p99_s"] == pytest.approx(0.0, abs=1e-12)


def test_half_the_announced_rate_fails_with_both_rates_in_the_message():
    report = feed(ConformanceMonitor(KEYS), 100, 0.020)
    rate = by_check(report)["rate"]
    assert rate.severity == FAIL
    assert "50.0 Hz measured, 100 Hz expected (PlantStatus), error -50.0 %" in rate.message
    assert not report.passed


def test_expect_hz_overrides_the_announced_rate():
    report = feed(ConformanceMonitor(KEYS, CheckLimits(expect_hz=50.0)), 100, 0.020)
    assert by_check(report)["rate"].severity == PASS


def test_wrong_layout_version_is_reported_as_bad_version_with_the_version_seen():
    def v2(step):
        data = bytearray(encode(sensors(step)))
        struct.pack_into("<H", data, 4, 2 * 256)
        return bytes(data)

    report = feed(ConformanceMonitor(KEYS), 50, 0.010, payload=v2)
    checks = by_check(report)
    assert checks["layout"].severity == FAIL
    assert "50 Sensors payloads rejected: bad_version x50 (first: 2.0, expected 1.0+)" in (
        checks["layout"].message)
    assert "speaks layout 1.0" in checks["layout"].message
    assert checks["sensors"].severity == FAIL and "0 valid Sensors" in checks["sensors"].message


def test_truncated_payload_is_a_bad_length_layout_error():
    report = feed(ConformanceMonitor(KEYS), 20, 0.010,
                  payload=lambda s: encode(sensors(s))[:-8])
    assert "bad_length x20" in by_check(report)["layout"].message


def test_missing_steps_beyond_the_allowed_fraction_fail_and_a_reset_does_not():
    steps = list(range(50)) + list(range(60, 100))  # 10 of 100 missing
    report = feed(ConformanceMonitor(KEYS, CheckLimits(expect_hz=90.0)), len(steps), 0.010,
                  steps=steps)
    assert by_check(report)["steps"].severity == FAIL
    assert "10 missing steps in 1 gaps" in by_check(report)["steps"].message
    report = feed(ConformanceMonitor(KEYS), 60, 0.010, steps=list(range(30)) + list(range(30)))
    assert by_check(report)["steps"].severity == PASS
    assert report.stats["resets"] == 1


def test_sim_time_that_does_not_advance_by_the_period_fails():
    report = feed(ConformanceMonitor(KEYS), 50, 0.010,
                  payload=lambda s: encode(sensors(s, time_ns=s * PERIOD_NS * 2)))
    steps = by_check(report)["steps"]
    assert steps.severity == FAIL and "time advanced 20 ms, expected 10 ms" in steps.message


def test_jitter_above_the_limit_fails():
    mon = ConformanceMonitor(KEYS)
    mon.on_liveliness(0.0, True)
    mon.on_status(0.0, encode(status()))
    t = 0.0
    for i in range(100):  # alternating 0 / 20 ms gaps: mean rate right, jitter 10 ms
        t += 0.020 if i % 2 else 0.0
        mon.on_sensors(t, encode(sensors(i)))
    report = mon.report(t, t)
    assert by_check(report)["rate"].severity == PASS
    tight = ConformanceMonitor(KEYS, CheckLimits(max_jitter_s=0.005))
    tight.on_liveliness(0.0, True)
    tight.on_status(0.0, encode(status()))
    t = 0.0
    for i in range(100):
        t += 0.020 if i % 2 else 0.0
        tight.on_sensors(t, encode(sensors(i)))
    jitter = by_check(tight.report(t, t))["jitter"]
    assert jitter.severity == FAIL and "= 10.00 ms" in jitter.message


def test_out_of_range_and_non_finite_valid_signals_fail_but_invalid_nan_is_fine():
    report = feed(ConformanceMonitor(KEYS), 20, 0.010,
                  payload=lambda s: encode(sensors(s, airspeed_m_s=500.0, q_rad_s=math.nan)))
    values = by_check(report)["values"]
    assert values.severity == FAIL
    assert "airspeed_m_s x20 (first: airspeed_m_s=500 m/s at step 0 outside [0, 200])" in (
        values.message)
    assert "q_rad_s x20" in values.message
    nan_state = dict.fromkeys(STATE_FIELDS[1:] + STATE_DERIVATIVE_FIELDS[1:], math.nan)
    report = feed(ConformanceMonitor(KEYS), 20, 0.010, payload=lambda s: encode(sensors(
        s, measurement_mode=MeasurementMode.OUTPUT_ONLY, valid_mask=OUTPUT_ONLY_VALID,
        **nan_state)))
    assert by_check(report)["values"].severity == PASS


def test_mask_that_contradicts_the_measurement_mode_fails():
    report = feed(ConformanceMonitor(KEYS), 20, 0.010, payload=lambda s: encode(sensors(
        s, measurement_mode=MeasurementMode.OUTPUT_ONLY)))
    assert "valid_mask=0x7f with OUTPUT_ONLY (expected 0x1)" in by_check(report)["values"].message


def test_liveliness_never_seen_or_lost_fails():
    mon = ConformanceMonitor(KEYS)
    for i in range(20):
        mon.on_sensors(i * 0.01, encode(sensors(i)))
    live = by_check(mon.report(0.2, 0.2))["liveliness"]
    assert live.severity == FAIL and "hfa/vfa1/@v1/alive/plant never seen" in live.message
    mon.on_liveliness(0.3, True)
    mon.on_liveliness(0.4, False)
    live = by_check(mon.report(0.5, 0.5))["liveliness"]
    assert live.message.endswith("lost 1 times, not alive at the end")


def test_lockstep_rate_and_missing_status_are_warnings_not_failures():
    report = feed(ConformanceMonitor(KEYS), 50, 0.010, st=status(sync=SyncMode.LOCKSTEP))
    assert by_check(report)["rate"].severity == WARN and report.passed
    mon = ConformanceMonitor(KEYS)
    mon.on_liveliness(0.0, True)
    for i in range(20):
        mon.on_sensors(i * 0.01, encode(sensors(i)))
    report = mon.report(0.2, 0.2)
    assert by_check(report)["status"].severity == WARN
    assert by_check(report)["rate"].severity == WARN and report.passed


def test_limits_are_validated():
    for bad in (dict(rate_tolerance=0.0), dict(max_jitter_s=-1.0), dict(min_samples=1),
                dict(expect_hz=math.nan), dict(max_gap_fraction=1.0)):
        with pytest.raises(ValueError):
            CheckLimits(**bad)


def test_a_bad_sensor_burst_payload_is_a_layout_error_too():
    mon = ConformanceMonitor(KEYS)
    mon.on_burst(0.0, encode(sensors(0)))  # a Sensors message on the burst key
    report = feed(mon, 20, 0.010)
    assert "1 SensorBurst payloads rejected: wrong_type x1" in by_check(report)["layout"].message
