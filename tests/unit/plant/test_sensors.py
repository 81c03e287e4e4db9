"""The plant's sensor sets (issue 15): what a sample gets, which derivatives are published,
and that Sensors and SensorBurst carry the same readings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hfa_bus import SensorValid
from hfa_bus.units import M_TO_FT
from plant_sim.core import PlantConfig, PlantCore
from plant_sim.sensors import TYPICAL, ChannelSpec, SensorModel, SensorSet, sensor_set

ROWS = np.tile(np.concatenate([[68.0, 0.05, 40000.0, 0.05, 0.0, 0.087, 0.0],
                               [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]), (20000, 1))


def test_ideal_is_the_default_and_changes_nothing():
    model = SensorModel(sensor_set("ideal"))
    assert model.ideal and model.apply(ROWS, 0.0025) is ROWS
    with pytest.raises(ValueError, match="unknown sensor set"):
        sensor_set("perfect")
    with pytest.raises(ValueError):
        sensor_set("typical", -1.0)


def test_typical_noise_has_the_data_sheet_std_in_si_units():
    out = SensorModel(TYPICAL, seed=3).apply(ROWS, 0.0025)
    std = np.std(out[:, :10] - ROWS[:, :10], axis=0)  # the measured slots used below
    assert std[0] / M_TO_FT == pytest.approx(0.1, rel=0.03)  # airspeed, m/s
    assert std[1] == pytest.approx(2e-3, rel=0.03)  # alpha, rad
    assert std[2] / M_TO_FT == pytest.approx(0.5, rel=0.03)  # baro altitude, m
    assert std[4] == pytest.approx(2e-3, rel=0.03)  # pitch gyro, rad/s
    assert std[7] / M_TO_FT == pytest.approx(0.02, rel=0.03)  # accelerometer, m/s^2


def test_only_real_sensors_give_derivatives_and_theta_dot_is_the_gyro_reading():
    out = SensorModel(TYPICAL, seed=1).apply(ROWS[:50], 0.0025)
    assert np.all(np.isnan(out[:, [8, 11, 13]]))  # alpha', q', eta_dot': not measured
    np.testing.assert_array_equal(out[:, 10], out[:, 4])  # theta' = q: the same reading
    np.testing.assert_array_equal(out[:, 12], out[:, 6])  # eta' = eta_dot (panel gyro)
    assert TYPICAL.missing_derivatives() == (1, 4, 6)


def test_scale_multiplies_std_and_bias_and_lag_and_quantization_act():
    sset = SensorSet("test", {"airspeed": ChannelSpec(std=0.0, bias=0.2, lag_s=0.1,
                                                       quant=0.05)})
    model = SensorModel(sset.scaled(0.5))
    step = ROWS[:200].copy()
    step[1:, 0] += 10.0 * M_TO_FT  # a 10 m/s step in the true airspeed after the first row
    out = model.apply(step, 0.01)
    q = 0.05 * M_TO_FT
    assert np.allclose(np.round(out[:, 0] / q) * q, out[:, 0])  # quantized
    assert out[0, 0] == pytest.approx(68.0 + 0.1 * M_TO_FT, abs=q)  # bias 0.2 x 0.5
    k = 10  # after one lag time constant: 63 % of the step
    assert (out[k, 0] - out[0, 0]) / (10.0 * M_TO_FT) == pytest.approx(0.63, abs=0.03)


def test_the_plant_publishes_one_reading_per_instant_and_flags_missing_derivatives():
    plant = PlantCore(PlantConfig(sensor_set="typical", sensor_scale=0.1, seed=7))
    for _ in range(3):
        plant.advance()
    s, b = plant.sensors(), plant.burst()
    assert s.valid_mask & SensorValid.NO_D_ALPHA and s.valid_mask & SensorValid.NO_D_Q
    assert not s.valid_mask & SensorValid.NO_D_AIRSPEED
    assert math.isnan(s.d_alpha_rad_s) and math.isfinite(s.d_airspeed_m_s2)
    last = b.n_samples - 1
    assert getattr(b, f"s{last}_airspeed_m_s") == s.airspeed_m_s  # the same sample
    assert plant.ground_truth().airspeed_m_s != s.airspeed_m_s  # the truth stays exact
    again = PlantCore(PlantConfig(sensor_set="typical", sensor_scale=0.1, seed=7))
    for _ in range(3):
        again.advance()
    assert again.sensors().airspeed_m_s == s.airspeed_m_s  # seeded


def test_a_bad_sensor_configuration_is_refused_at_start():
    with pytest.raises(ValueError, match="unknown sensor set"):
        PlantConfig(sensor_set="noisy")
    with pytest.raises(ValueError):
        PlantConfig(sensor_set="typical", sensor_scale=float("nan"))
