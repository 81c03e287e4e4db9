"""Codec: bit-exact round trips and every rejection path, counted."""

from __future__ import annotations

import logging
import random
import struct

import pytest

from hfa_bus import (
    ActuatorCommand,
    DecodeError,
    DecodeReason,
    DropCounter,
    EncodeError,
    PlantStatus,
    Sensors,
    SimControl,
    decode,
    encode,
)
from hfa_bus.codec import decode_header
from hfa_bus.messages import HEADER_SIZE, LAYOUT_VERSION, MAGIC, SimAction, spec
from tests.unit.bus.conftest import ODD_NAN, random_message


def float_bits(msg) -> list[int | bytes]:
    """Field values with floats as raw IEEE bits, so NaN payloads compare exactly."""
    return [struct.pack("<d", getattr(msg, f.name)) if f.is_float else getattr(msg, f.name)
            for f in spec(msg).fields]


def command(step: int = 7, **kw) -> ActuatorCommand:
    values = dict(time_ns=70_000_000, thrust_n=176.6, delta_ac_rad=0.0, delta_ao_rad=0.0265,
                  delta_ec_rad=-0.0025, delta_eo_rad=-0.0577)
    values.update(kw)
    return ActuatorCommand(step=step, **values)


def test_random_messages_round_trip_bit_exactly(msg_spec):
    rng = random.Random(20261213 + msg_spec.type_id)
    for _ in range(200):
        msg = random_message(msg_spec, rng, specials=0.3)
        data = encode(msg)
        assert len(data) == msg_spec.size
        back = decode(data, msg_spec.cls)
        assert type(back) is msg_spec.cls
        assert float_bits(back) == float_bits(msg)
        assert encode(back) == data


def test_nan_payload_and_infinities_survive():
    msg = command(thrust_n=ODD_NAN, delta_ac_rad=float("inf"), delta_ao_rad=float("-inf"),
                  delta_ec_rad=-0.0)
    back = decode(encode(msg))
    assert struct.pack("<d", back.thrust_n) == struct.pack("<Q", 0xFFF0_0000_DEAD_BEEF)
    assert back.delta_ac_rad == float("inf") and back.delta_ao_rad == float("-inf")
    assert struct.pack("<d", back.delta_ec_rad) == struct.pack("<d", -0.0)


def test_header_layout_is_magic_version_type_step_time():
    data = encode(command(step=2**64 - 1, time_ns=-5))
    assert data[:4] == MAGIC
    assert struct.unpack_from("<HHQq", data, 4) == (LAYOUT_VERSION, 2, 2**64 - 1, -5)
    assert struct.unpack_from("<d", data, HEADER_SIZE)[0] == 176.6
    assert decode_header(data).step == 2**64 - 1


def test_enum_fields_decode_to_their_enum_members():
    msg = SimControl(step=1, time_ns=0, action=SimAction.RESET_TO_TRIM, reserved=0,
                     eta_rad=0.0873, speed_factor=float("nan"))
    back = decode(encode(msg))
    assert back.action is SimAction.RESET_TO_TRIM


def reason_of(data, expected=None) -> DecodeReason:
    with pytest.raises(DecodeError) as info:
        decode(data, expected)
    return info.value.reason


GOOD = encode(command())


def _with_version(data: bytes, version: int) -> bytes:
    return data[:4] + struct.pack("<H", version) + data[6:]


def _with_type(data: bytes, type_id: int) -> bytes:
    return data[:6] + struct.pack("<H", type_id) + data[8:]


BAD_PAYLOADS = {
    DecodeReason.TOO_SHORT: (GOOD[:HEADER_SIZE - 1], None),
    DecodeReason.BAD_MAGIC: (b"HFA2" + GOOD[4:], None),
    DecodeReason.BAD_VERSION: (_with_version(GOOD, LAYOUT_VERSION + 256), None),
    DecodeReason.UNKNOWN_TYPE: (_with_type(GOOD, 999), None),
    DecodeReason.WRONG_TYPE: (GOOD, Sensors),
    DecodeReason.BAD_LENGTH: (GOOD + b"\0", None),
    DecodeReason.BAD_ENUM: (encode(SimControl(step=0, time_ns=0, action=SimAction.PAUSE,
                                               reserved=0, eta_rad=0.0, speed_factor=1.0))
                            [:24] + struct.pack("<I", 77) + bytes(20), None),
}


@pytest.mark.parametrize("reason", list(BAD_PAYLOADS), ids=lambda r: r.value)
def test_each_malformed_payload_is_rejected_with_its_reason(reason):
    data, expected = BAD_PAYLOADS[reason]
    assert reason_of(data, expected) is reason


def test_truncated_body_is_a_length_error():
    assert reason_of(GOOD[:-8]) is DecodeReason.BAD_LENGTH
    assert reason_of(b"") is DecodeReason.TOO_SHORT


def test_older_major_is_rejected_but_newer_minor_with_appended_fields_is_accepted():
    assert reason_of(_with_version(GOOD, LAYOUT_VERSION - 256)) is DecodeReason.BAD_VERSION
    newer = _with_version(GOOD, LAYOUT_VERSION + 1) + struct.pack("<d", 1.0)
    assert decode(newer) == command()
    # A newer minor that is shorter than our layout cannot be read.
    assert reason_of(_with_version(GOOD, LAYOUT_VERSION + 1)[:-8]) is DecodeReason.BAD_LENGTH
    # Same minor: the appended bytes are a length error.
    assert reason_of(GOOD + bytes(8)) is DecodeReason.BAD_LENGTH


def test_decode_accepts_bytearray_and_memoryview():
    assert decode(bytearray(GOOD)) == command()
    assert decode(memoryview(GOOD)) == command()


@pytest.mark.parametrize("bad", [{"step": -1}, {"step": 2**64}, {"thrust_n": "x"}])
def test_values_outside_wire_types_raise_encode_error(bad):
    with pytest.raises(EncodeError):
        encode(command(**bad))


def test_encoding_a_non_message_is_a_key_error():
    with pytest.raises(KeyError):
        encode(object())


def test_drop_counter_counts_every_reason_and_never_raises():
    drops = DropCounter("test", logger=logging.getLogger("test.quiet"))
    for data, expected in BAD_PAYLOADS.values():
        assert drops.decode(data, expected) is None
    assert drops.decode(None) is None  # not bytes at all: an internal error, still counted
    assert drops.decode(GOOD, ActuatorCommand) == command()
    counts = drops.counts
    assert all(counts[r] == 1 for r in BAD_PAYLOADS)
    assert counts[DecodeReason.INTERNAL] == 1
    assert drops.total == len(BAD_PAYLOADS) + 1
    assert drops.accepted == 1


def test_drop_counter_logs_first_drop_then_at_most_once_per_interval(caplog):
    now = [100.0]
    drops = DropCounter("hfa/x/@v1/actuator_cmd", log_interval_s=5.0, clock=lambda: now[0])
    with caplog.at_level(logging.WARNING, logger="hfa_bus"):
        for _ in range(50):
            drops.decode(b"junk")
        now[0] += 5.0
        drops.decode(b"junk")
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 2
    assert "too_short" in lines[0] and "actuator_cmd" in lines[0]
    assert "+49 more" in lines[1]
    assert drops.counts[DecodeReason.TOO_SHORT] == 51


def test_drop_counter_summary_is_one_line_with_the_reasons_seen():
    drops = DropCounter("hfa/x/@v1/actuator_cmd", logger=logging.getLogger("test.quiet"))
    assert drops.summary() == "hfa/x/@v1/actuator_cmd: 0 accepted, 0 rejected"
    drops.decode(GOOD, ActuatorCommand)
    drops.decode(b"junk")
    drops.decode(b"junk")
    drops.decode(b"XXXX" + GOOD[4:], ActuatorCommand)
    assert drops.summary() == ("hfa/x/@v1/actuator_cmd: 1 accepted, 3 rejected "
                               "(too_short 2, bad_magic 1)")


def test_status_counters_round_trip_at_uint64_extremes():
    msg = PlantStatus(step=0, time_ns=0, sync_mode=0, model=1, watchdog=2, paused=1,
                      eta0_rad=0.0873, speed_factor=1.0, sensor_period_ns=10_000_000,
                      commands_applied=2**64 - 1, commands_dropped=0, commands_late=1,
                      command_timeouts=2**63)
    back = decode(encode(msg))
    assert back.commands_applied == 2**64 - 1 and back.command_timeouts == 2**63
    assert back.model == 1 and back.watchdog == 2


def test_float_fast_path_is_byte_for_byte_the_codec(msg_spec):
    # encode_floats / decode_floats (the per-step path) derive from the same definitions.
    import numpy as np

    from hfa_bus import decode_floats, encode_floats

    rng = random.Random(7 + msg_spec.type_id)
    for _ in range(50):
        msg = random_message(msg_spec, rng, specials=0.3)
        body = [getattr(msg, f.name) for f in msg_spec.body]
        n_floats = len(body) - next((i for i in range(len(body), 0, -1)
                                     if not msg_spec.body[i - 1].is_float), 0)
        head, floats = body[:len(body) - n_floats], np.array(body[len(body) - n_floats:])
        head_wire = tuple(h if isinstance(h, float) else int(h) for h in head)
        data = encode_floats(msg_spec.cls, msg.step, msg.time_ns, head_wire, floats)
        assert data == encode(msg)
        view = decode_floats(data, msg_spec.cls)
        assert (view.header.step, view.header.time_ns) == (msg.step, msg.time_ns)
        assert [struct.pack('<d', h) if isinstance(h, float) else h for h in view.head] == [
            struct.pack('<d', h) if isinstance(h, float) else h for h in head]
        assert view.floats.tobytes() == floats.tobytes()


@pytest.mark.parametrize("reason", list(BAD_PAYLOADS), ids=lambda r: r.value)
def test_float_fast_path_rejects_what_decode_rejects(reason):
    from hfa_bus import decode_floats

    data, expected = BAD_PAYLOADS[reason]
    cls = expected or (SimControl if reason is DecodeReason.BAD_ENUM else ActuatorCommand)
    with pytest.raises(DecodeError) as info:
        decode_floats(data, cls)
    assert info.value.reason is reason
    counter = DropCounter("fast")
    assert counter.decode_floats(data, cls) is None
    assert counter.total == 1
