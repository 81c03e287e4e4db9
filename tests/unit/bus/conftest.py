"""Shared helpers for the bus unit tests: seeded random messages."""

from __future__ import annotations

import enum
import random
import struct

import pytest

from hfa_bus.messages import MessageSpec, all_specs

SPECIAL_FLOATS = (float("nan"), float("inf"), float("-inf"), -0.0, 5e-324, 1.7976931348623157e308)
# A NaN with a non-default payload and the sign bit set: must survive bit-exactly.
ODD_NAN = struct.unpack("<d", struct.pack("<Q", 0xFFF0_0000_DEAD_BEEF))[0]


def random_message(s: MessageSpec, rng: random.Random, specials: float = 0.2):
    """A message of type ``s`` with random valid values (some floats NaN/inf/denormal)."""
    values = {}
    for f in s.fields:
        if f.enum is not None and issubclass(f.enum, enum.IntFlag):
            values[f.name] = f.enum(sum(m.value for m in f.enum if rng.random() < 0.5))
        elif f.enum is not None:
            values[f.name] = rng.choice(list(f.enum))
        elif f.is_float:
            r = rng.random()
            if r < specials / 2:
                values[f.name] = rng.choice(SPECIAL_FLOATS)
            elif r < specials:
                values[f.name] = ODD_NAN
            else:
                values[f.name] = rng.uniform(-1e3, 1e3)
        else:
            lo, hi = int(max(f.lo, -(2**63))), int(min(f.hi, 2**64 - 1))
            values[f.name] = rng.choice([lo, hi, rng.randint(lo, hi)])
    return s.cls(**values)


@pytest.fixture(params=all_specs(), ids=lambda s: s.name)
def msg_spec(request) -> MessageSpec:
    """Every message definition in turn."""
    return request.param
