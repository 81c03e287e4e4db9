"""The message definitions are self-consistent (the single source of every layout)."""

from __future__ import annotations

import dataclasses

import pytest

from hfa_bus import messages as m
from hfa_bus.messages import HEADER_SIZE, all_specs, spec

SI_UNITS = {"-", "ns", "m", "m/s", "m/s^2", "rad", "rad/s", "rad/s^2", "N", "N/s"}


def test_type_ids_and_keys_are_unique():
    specs = all_specs()
    assert len({s.type_id for s in specs}) == len(specs)
    assert len({s.key_suffix for s in specs}) == len(specs)
    assert [s.name for s in specs] == ["Sensors", "ActuatorCommand", "PlantStatus",
                                       "GroundTruth", "SimControl", "AutopilotStatus",
                                       "SensorBurst", "SimSensors"]


def test_body_offsets_are_contiguous_and_floats_8_byte_aligned(msg_spec):
    offset = HEADER_SIZE
    for f in msg_spec.body:
        assert f.offset == offset
        if f.is_float:
            assert f.offset % 8 == 0, f.name  # a C struct without packing matches too
        offset += f.size
    assert msg_spec.size == offset
    assert [f.offset for f in msg_spec.fields[:2]] == [8, 16]


def test_every_field_has_an_si_unit_and_a_meaning(msg_spec):
    for f in msg_spec.fields:
        assert f.unit in SI_UNITS, (msg_spec.name, f.name, f.unit)
        assert f.meaning.strip(), (msg_spec.name, f.name)
        assert f.lo <= f.hi


def test_shared_signals_have_identical_units_and_ranges_everywhere():
    seen: dict[str, tuple] = {}
    for s in all_specs():
        for f in s.body:
            if f.name in seen:
                assert seen[f.name] == (f.wire, f.unit, f.lo, f.hi), f.name
            seen[f.name] = (f.wire, f.unit, f.lo, f.hi)


def test_sensors_carry_state_derivatives_and_actuators_in_model_order():
    names = [f.name for f in spec(m.Sensors).body]
    assert names[:2] == ["measurement_mode", "valid_mask"]
    expected = (m.STATE_FIELDS + m.STATE_DERIVATIVE_FIELDS + m.ACTUATOR_FIELDS
                + m.ACTUATOR_RATE_FIELDS)
    assert tuple(names[2:]) == expected
    truth = [f.name for f in spec(m.GroundTruth).body]
    assert tuple(truth) == m.STATE_FIELDS + m.STATE_DERIVATIVE_FIELDS + m.ACTUATOR_FIELDS
    cmd = [f.name for f in spec(m.ActuatorCommand).body]
    assert tuple(cmd) == m.ACTUATOR_FIELDS


def test_valid_masks_cover_one_bit_per_state_and_one_per_unmeasured_derivative():
    state_bits = [b for b in m.SensorValid if b.value < 1 << m.NO_DERIVATIVE_SHIFT]
    missing_bits = [b for b in m.SensorValid if b.value >= 1 << m.NO_DERIVATIVE_SHIFT]
    assert len(state_bits) == len(missing_bits) == len(m.STATE_FIELDS)
    assert m.FULL_STATE_VALID == sum(b.value for b in state_bits)
    assert m.OUTPUT_ONLY_VALID == m.SensorValid.AIRSPEED
    for i, (state, missing) in enumerate(zip(state_bits, missing_bits, strict=True)):
        assert state.value == 1 << i and missing.value == 1 << (m.NO_DERIVATIVE_SHIFT + i)
        assert missing.name == "NO_D_" + state.name


def test_messages_are_frozen():
    cmd = m.ActuatorCommand(step=1, time_ns=2, thrust_n=3.0, delta_ac_rad=0.0,
                            delta_ao_rad=0.0, delta_ec_rad=0.0, delta_eo_rad=0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cmd.step = 2  # type: ignore[misc]


def test_a_field_without_wire_description_is_refused():
    with pytest.raises(TypeError, match="no wire description"):
        @m.message(type_id=99, key="bogus", direction="-", step="-")
        class Bogus:  # noqa: F841 - the decorator must refuse it
            step: int = 0


def test_a_reused_type_id_is_refused():
    with pytest.raises(TypeError, match="reuses"):
        @m.message(type_id=1, key="other", direction="-", step="-")
        class Clash:  # noqa: F841
            step: int = m._step("")
            time_ns: int = m._time_ns()
