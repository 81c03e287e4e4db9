"""The SI bus boundary: plant (imperial -> SI) and autopilot (SI -> imperial) agree exactly."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from autopilot.boundary import burst_from_message, command_message, measurement_from_sensors
from hfa_bus import MeasurementMode, SensorBurst, decode, encode
from hfa_bus.messages import BURST_MAX_SAMPLES, burst_field
from plant_sim.boundary import burst_message, sensors_message


def test_burst_slots_follow_the_declared_field_order():
    names = [f.name for f in dataclasses.fields(SensorBurst)]
    assert names[4] == burst_field(0, "airspeed_m_s")
    assert names[-1] == burst_field(BURST_MAX_SAMPLES - 1, "d_eta_dot_rad_s2")


def test_burst_survives_the_bus_to_the_autopilot_in_imperial_units():
    rng = np.random.default_rng(5)
    sub = rng.normal(size=(4, 14))
    sub[:, 0] += 68.0
    msg = decode(encode(burst_message(7, 70_000_000, MeasurementMode.FULL_STATE, sub,
                                      2_500_000)))
    b = burst_from_message(msg)
    assert b.step == 7 and math.isclose(b.h_sub_s, 0.0025)
    np.testing.assert_allclose(b.airspeed_ft_s, sub[:, 0], rtol=1e-15)
    np.testing.assert_allclose(b.x_dot, sub[:, 7:], rtol=1e-15)
    out = burst_from_message(burst_message(7, 0, MeasurementMode.OUTPUT_ONLY, sub, 2_500_000))
    np.testing.assert_allclose(out.airspeed_ft_s, sub[:, 0], rtol=1e-15)
    np.testing.assert_allclose(out.x_dot[:, 0], sub[:, 7], rtol=1e-15)  # V' is an output too
    assert np.all(np.isnan(out.x_dot[:, 1:]))


def test_output_only_sensors_carry_airspeed_and_actuators_only():
    x = np.array([68.0, 0.05, 40000.0, 0.05, 0.0, 0.1, 0.0])
    m = measurement_from_sensors(sensors_message(3, 0, MeasurementMode.OUTPUT_ONLY, x,
                                                 np.zeros(7), np.ones(5), np.zeros(5)))
    assert not m.full_state and m.usable
    assert math.isclose(m.airspeed_ft_s, 68.0) and np.all(np.isnan(m.x[1:]))
    np.testing.assert_allclose(m.u, np.ones(5))


@pytest.mark.parametrize("mode", list(MeasurementMode))
def test_per_step_payloads_equal_the_message_path(mode):
    # The plant's payload builders and the autopilot's view decoders are the fast path of
    # the same messages: same bytes, same imperial values.
    from autopilot.boundary import burst_from_view, command_payload, measurement_from_view
    from hfa_bus import ActuatorCommand, SensorBurst, Sensors, decode_floats
    from plant_sim.boundary import (
        burst_payload,
        ground_truth_message,
        ground_truth_payload,
        sensors_payload,
    )

    rng = np.random.default_rng(11)
    x, xd, u, ur = (rng.normal(size=k) for k in (7, 7, 5, 5))
    x[0] += 68.0
    args = (9, 90_000_000, mode, x, xd, u, ur)
    assert sensors_payload(*args) == encode(sensors_message(*args))
    a = measurement_from_sensors(sensors_message(*args))
    b = measurement_from_view(decode_floats(sensors_payload(*args), Sensors))
    for field in ("x", "x_dot", "u", "u_rate"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert (a.step, a.time_ns, a.full_state, a.usable) == (b.step, b.time_ns, b.full_state,
                                                           b.usable)
    sub = rng.normal(size=(4, 14))
    assert burst_payload(9, 0, mode, sub, 2_500_000) == encode(
        burst_message(9, 0, mode, sub, 2_500_000))
    bv = burst_from_view(decode_floats(burst_payload(9, 0, mode, sub, 2_500_000), SensorBurst))
    bm = burst_from_message(burst_message(9, 0, mode, sub, 2_500_000))
    np.testing.assert_array_equal(bv.x_dot, bm.x_dot)
    np.testing.assert_array_equal(bv.airspeed_ft_s, bm.airspeed_ft_s)
    assert ground_truth_payload(9, 0, x, xd, u) == encode(ground_truth_message(9, 0, x, xd, u))
    assert command_payload(9, 0, u) == encode(command_message(9, 0, u))
    assert decode(command_payload(9, 0, u), ActuatorCommand).step == 9
