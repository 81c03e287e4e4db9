"""The SI bus boundary: plant (imperial -> SI) and autopilot (SI -> imperial) agree exactly."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from autopilot.boundary import burst_from_message, measurement_from_sensors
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
