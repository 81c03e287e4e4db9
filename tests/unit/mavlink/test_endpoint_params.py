"""Parameter protocol: list, read, set with echo to all links, C-cast encoding."""

import struct

import pytest

from autopilot.mavlink.codec import mavlink
from autopilot.mavlink.params_protocol import decode_value, encode_value
from autopilot.parameters import PARAMETERS, ParameterStore, ParamType

from .conftest import of_type


def _set(client, name, value, ptype=mavlink.MAV_PARAM_TYPE_REAL32, now_s=1.0):
    return client.send(mavlink.MAVLink_param_set_message(1, 1, name.encode(), value, ptype),
                       now_s)


def test_request_list_sends_every_parameter_once_with_count_and_index(world):
    _, msgs = world.gcs.send(mavlink.MAVLink_param_request_list_message(1, 0), 1.0)
    pv = of_type(msgs, "PARAM_VALUE")
    assert [m.param_id for m in pv] == [d.name for d in PARAMETERS]
    assert {m.param_count for m in pv} == {len(PARAMETERS)}
    assert [m.param_index for m in pv] == list(range(len(PARAMETERS)))


def test_list_goes_only_to_the_requesting_link(world):
    out, _ = world.gcs.send(mavlink.MAVLink_param_request_list_message(1, 1), 1.0)
    assert {o.link for o in out} == {"gcs"}


def test_types_are_int32_or_real32_and_c_cast_encoded(world):
    _, msgs = world.gcs.send(mavlink.MAVLink_param_request_list_message(1, 1), 1.0)
    by_name = {m.param_id: m for m in of_type(msgs, "PARAM_VALUE")}
    n = by_name["EXC_NSINES"]
    assert n.param_type == mavlink.MAV_PARAM_TYPE_INT32 and n.param_value == 50.0
    assert by_name["AS_MAX"].param_type == mavlink.MAV_PARAM_TYPE_REAL32
    assert encode_value(7) == 7.0


def test_c_cast_codec_carries_every_value_exactly_and_the_store_types_it():
    """C-cast: the value travels as a float whatever its type, so the codec takes no type;
    every INT32 value the table allows is exact in a float32 (|v| < 2**24), and an INT32
    comes back out of the store as an int (6.0 -> 6) or is refused when it is not one."""
    for d in PARAMETERS:
        if d.type is ParamType.INT32:
            assert max(abs(d.minimum), abs(d.maximum)) < 2**24, d.name
        for v in (d.minimum, d.default, d.maximum):
            wire = struct.unpack("<f", struct.pack("<f", encode_value(v)))[0]  # float32 on air
            assert type(encode_value(v)) is float and decode_value(wire) == pytest.approx(v,
                                                                                          rel=1e-7)
            if d.type is ParamType.INT32:
                assert decode_value(wire) == v
    store = ParameterStore()
    assert store.set("EXC_NSINES", decode_value(encode_value(12))).ok
    assert type(store.get("EXC_NSINES")) is int and store.get("EXC_NSINES") == 12
    assert not store.set("EXC_NSINES", decode_value(12.5)).ok


def test_read_by_name_and_by_index(world):
    _, msgs = world.gcs.send(mavlink.MAVLink_param_request_read_message(
        1, 1, b"AS_CRUISE", -1), 1.0)
    (pv,) = of_type(msgs, "PARAM_VALUE")
    assert pv.param_value == pytest.approx(20.7264, abs=1e-5)
    _, msgs = world.gcs.send(mavlink.MAVLink_param_request_read_message(1, 1, b"", 0), 1.0)
    assert of_type(msgs, "PARAM_VALUE")[0].param_id == PARAMETERS[0].name


def test_unknown_read_gets_no_answer(world):
    _, msgs = world.gcs.send(mavlink.MAVLink_param_request_read_message(
        1, 1, b"NOPE", -1), 1.0)
    _, msgs2 = world.gcs.send(mavlink.MAVLink_param_request_read_message(1, 1, b"", 999), 1.0)
    assert not of_type(msgs + msgs2, "PARAM_VALUE")


def test_accepted_set_is_echoed_once_to_every_link(world):
    out, msgs = _set(world.gcs, "AS_MAX", 28.0)
    assert world.params.get("AS_MAX") == 28.0
    for client in (world.gcs, world.api):
        echoes = [m for m in of_type(client.decode(out), "PARAM_VALUE")]
        assert [(m.param_id, m.param_value) for m in echoes] == [("AS_MAX", 28.0)]


@pytest.mark.parametrize("name,value", [("AS_MAX", 99.0), ("AS_MAX", float("nan")),
                                        ("IRL_K0_0", 5.0)])
def test_rejected_set_echoes_the_unchanged_value(world, name, value):
    before = world.params.get(name)
    out, msgs = _set(world.gcs, name, value)
    assert world.params.get(name) == before
    (pv,) = of_type(msgs, "PARAM_VALUE")
    assert pv.param_value == before
    assert of_type(world.api.decode(out), "PARAM_VALUE")
    assert of_type(msgs, "STATUSTEXT")


def test_int32_set_is_stored_as_integer(world):
    _set(world.gcs, "EXC_NSINES", 80.0, mavlink.MAV_PARAM_TYPE_INT32)
    assert world.params.get("EXC_NSINES") == 80


def test_internal_change_is_echoed_to_all_links_on_the_next_tick(world):
    world.params.set_internal("IRL_K1_6", 0.75)
    out = world.ep.tick(0.5)
    for client in (world.gcs, world.api):
        pv = [m for m in of_type(client.decode(out), "PARAM_VALUE") if m.param_id == "IRL_K1_6"]
        assert pv and pv[0].param_value == 0.75


def test_learning_result_reaches_the_gcs_as_parameters(world):
    world.gcs.command(mavlink.MAV_CMD_DO_AUTOTUNE_ENABLE, 1, now_s=0.0)
    msgs = world.gcs.decode(world.run(0.0, 4.0))
    names = {m.param_id for m in of_type(msgs, "PARAM_VALUE")}
    assert {"IRL_STATUS", "IRL_K0_0", "IRL_K1_6", "IRL_K_VALID"} <= names
    texts = [m.text for m in of_type(msgs, "STATUSTEXT")]
    assert "Learning done: gain applied" in texts
