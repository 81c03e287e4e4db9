"""Seeded malformed bus payloads: each one is rejected by the codec by construction (and
checked to be), so a receiver's drop count can be compared with what was sent, exactly."""

from __future__ import annotations

import enum
import random
import struct

from hfa_bus import DecodeError, decode, encode
from hfa_bus.messages import HEADER_SIZE, LAYOUT_MAJOR, all_specs

KINDS = ("noise", "truncated", "lengthened", "bad_magic", "bad_version", "unknown_type",
         "wrong_type", "bad_enum")


def template(cls: type) -> bytes:
    """A valid payload of ``cls``: zero numbers, the first member of each enum."""
    spec = next(s for s in all_specs() if s.cls is cls)
    values = {}
    for f in spec.fields:
        if f.enum is not None:
            values[f.name] = f.enum(0) if issubclass(f.enum, enum.IntFlag) else next(iter(f.enum))
        else:
            values[f.name] = 0 if f.struct_char in "IQq" else 0.0
    return encode(cls(**values))


_UNKNOWN_TYPES = [t for t in range(64) if t not in {s.type_id for s in all_specs()}]


def _enum_fields(cls: type) -> list[tuple[int, list[int]]]:
    """(byte offset, small values that are no member) of each enum field of ``cls`` that
    rejects unknown values (flags take any bits)."""
    spec = next(s for s in all_specs() if s.cls is cls)
    out, offset = [], HEADER_SIZE
    for f in spec.body:
        if f.enum is not None and not issubclass(f.enum, enum.IntFlag):
            members = {m.value for m in f.enum}
            out.append((offset, [v for v in range(64) if v not in members]))
        offset += f.size
    return out


def _candidate(kind: str, rng: random.Random, valid: bytes, others: list[bytes],
               fields: list[tuple[int, list[int]]]) -> bytes:
    b = bytearray(valid)
    if kind == "noise":
        return rng.randbytes(rng.randint(0, 2 * len(valid)))
    if kind == "truncated":
        return valid[: rng.randrange(len(valid))]
    if kind == "lengthened":
        return valid + rng.randbytes(rng.randint(1, 64))
    if kind == "bad_magic":
        i = rng.randrange(4)
        b[i] ^= rng.randint(1, 255)
        return bytes(b)
    if kind == "bad_version":
        major = rng.choice([m for m in range(256) if m != LAYOUT_MAJOR])
        struct.pack_into("<H", b, 4, major * 256 + rng.randrange(256))
        return bytes(b)
    if kind == "unknown_type":
        t = rng.choice(_UNKNOWN_TYPES) if rng.random() < 0.5 else rng.randrange(64, 65536)
        struct.pack_into("<H", b, 6, t)
        return bytes(b)
    if kind == "wrong_type":
        return rng.choice(others)
    if not fields:  # no enum to break: break the length instead
        return valid[:-1]
    offset, bad_values = rng.choice(fields)
    bad = rng.choice(bad_values) if rng.random() < 0.5 else rng.randrange(64, 1 << 32)
    struct.pack_into("<I", b, offset, bad)
    return bytes(b)


def malformed(cls: type, n: int, seed: int) -> list[bytes]:
    """``n`` payloads that must all be refused as ``cls``, the kinds in equal shares."""
    rng = random.Random(seed)
    valid = template(cls)
    others = [template(s.cls) for s in all_specs() if s.cls is not cls]
    fields = _enum_fields(cls)
    out: list[bytes] = []
    while len(out) < n:
        p = _candidate(KINDS[len(out) % len(KINDS)], rng, valid, others, fields)
        try:
            decode(p, cls)
        except DecodeError:
            out.append(p)
        # else: noise that happens to be a valid payload (never seen): draw again
    return out
