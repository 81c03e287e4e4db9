"""ControlSettings' defaults are the parameter table's (one source of defaults)."""

import dataclasses
import math

import pytest

from autopilot.parameters import PARAMETERS, ParameterStore
from autopilot.settings import DEFAULT_VALUES, ControlSettings, control_settings
from hfa_bus.units import M_TO_FT


def test_a_default_settings_object_is_the_one_built_from_the_table():
    assert ControlSettings() == control_settings(ParameterStore().values())
    assert ControlSettings() == ControlSettings.from_parameters({})


def test_every_parameter_backed_field_follows_its_parameter():
    # each parameter moved off its default must move the settings (or be no setting at all)
    moved = []
    for d in PARAMETERS:
        if d.read_only or d.name.startswith(("TEL_", "SIM_", "AS_CRUISE", "CTRL_")):
            continue
        value = d.maximum if d.default != d.maximum else d.minimum
        if d.name in ("AS_MIN", "EXC_W_MIN", "EXC_A2_W_MIN"):
            value = d.minimum  # keep the ordering rules' pairs valid
        values = {d.name: value}
        if d.name.startswith(("IRL_A2_WINDOW", "EXC_A2_")):
            values["IRL_ALGO"] = 2
        if ControlSettings.from_parameters(values) != ControlSettings.from_parameters(
                {k: v for k, v in values.items() if k != d.name}):
            moved.append(d.name)
    assert "IRL_REFINE" in moved and "IRL_A2_COST" in moved and "EXC_RMS" in moved
    assert len(moved) >= 40


def test_units_are_converted_once_and_algorithm_2_takes_its_own_window():
    s = ControlSettings.from_parameters({"AS_MAX": 22.0, "IRL_ALGO": 2})
    assert s.airspeed_max_ft_s == pytest.approx(22.0 * M_TO_FT, rel=1e-12)
    assert s.window_s == DEFAULT_VALUES["IRL_A2_WINDOW"]
    assert s.band_rad_s[0] == DEFAULT_VALUES["EXC_A2_W_MIN"]
    assert ControlSettings().excursion_eta_rad == pytest.approx(math.radians(0.5))


def test_an_unknown_parameter_name_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown parameters: NOPE"):
        ControlSettings.from_parameters({"NOPE": 1.0})


def test_non_parameter_fields_pass_through():
    s = ControlSettings.from_parameters({}, seed=7, steady_time_s=3.0)
    assert (s.seed, s.steady_time_s) == (7, 3.0)
    assert dataclasses.replace(s, seed=0, steady_time_s=10.0) == ControlSettings()
