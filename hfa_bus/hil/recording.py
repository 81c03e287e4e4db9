"""The recording file format of the HIL tools (pure: bytes in, records out).

A recording is what a recorder heard on a vehicle's keys, payloads kept exactly as
they travelled (so a replay publishes the same bytes)::

    file header (8 bytes):  magic b"HFAR", u16 format version (1), u16 reserved (0)
    each record (22 bytes + payload), little-endian:
        i64  wall_ns     wall time since the recording started, ns
        i64  time_ns     simulation time from the payload header (0 if it has none)
        u16  type_id     message type of the key it was heard on (hfa_bus.messages)
        u32  length      payload length in bytes
        ...  payload     the encoded bus payload

Records are in arrival order. The vehicle name is not stored: a replay may
publish under any vehicle.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import BinaryIO

from hfa_bus.codec import DecodeError, decode_header
from hfa_bus.messages import all_specs, spec

FILE_MAGIC = b"HFAR"
FORMAT_VERSION = 1
_FILE_HEADER = struct.Struct("<4sHH")
_RECORD = struct.Struct("<qqHI")
MAX_PAYLOAD = 1 << 16
"""Longest payload accepted (the largest message is a few hundred bytes)."""

_BY_TYPE = {s.type_id: s.cls for s in all_specs()}


class RecordingError(ValueError):
    """A file that is not a readable recording (the message says where and why)."""


@dataclass(frozen=True)
class Record:
    """One payload heard on the bus."""

    wall_ns: int
    time_ns: int
    topic: type
    """The message class whose key the payload was heard on."""
    payload: bytes


def make_record(wall_ns: int, topic: type, payload: bytes) -> Record:
    """A record, with ``time_ns`` taken from the payload header when it has a valid one."""
    try:
        time_ns = decode_header(payload).time_ns
    except DecodeError:
        time_ns = 0
    return Record(wall_ns, time_ns, topic, bytes(payload))


def file_header() -> bytes:
    return _FILE_HEADER.pack(FILE_MAGIC, FORMAT_VERSION, 0)


def pack_record(rec: Record) -> bytes:
    if len(rec.payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(rec.payload)} bytes is longer than {MAX_PAYLOAD}")
    return _RECORD.pack(rec.wall_ns, rec.time_ns, spec(rec.topic).type_id,
                        len(rec.payload)) + rec.payload


def write_recording(f: BinaryIO, records: Iterable[Record]) -> int:
    """Write a whole recording to ``f``; returns the number of records."""
    f.write(file_header())
    n = 0
    for rec in records:
        f.write(pack_record(rec))
        n += 1
    return n


def read_recording(f: BinaryIO) -> Iterator[Record]:
    """Records of the recording ``f``, in order.

    Raises
    ------
    RecordingError
        Bad magic or format version, unknown topic, or a truncated record.
    """
    head = f.read(_FILE_HEADER.size)
    if len(head) < _FILE_HEADER.size:
        raise RecordingError(f"not a recording: {len(head)} bytes, no file header")
    magic, version, _ = _FILE_HEADER.unpack(head)
    if magic != FILE_MAGIC:
        raise RecordingError(f"not a recording: magic {magic!r} != {FILE_MAGIC!r}")
    if version != FORMAT_VERSION:
        raise RecordingError(f"recording format {version}, this reader knows {FORMAT_VERSION}")
    index = 0
    while True:
        raw = f.read(_RECORD.size)
        if not raw:
            return
        if len(raw) < _RECORD.size:
            raise RecordingError(f"record {index}: truncated header ({len(raw)} bytes)")
        wall_ns, time_ns, type_id, length = _RECORD.unpack(raw)
        topic = _BY_TYPE.get(type_id)
        if topic is None:
            raise RecordingError(f"record {index}: unknown topic type id {type_id}")
        if length > MAX_PAYLOAD:
            raise RecordingError(f"record {index}: payload length {length} > {MAX_PAYLOAD}")
        payload = f.read(length)
        if len(payload) < length:
            raise RecordingError(f"record {index}: truncated payload "
                                 f"({len(payload)} of {length} bytes)")
        yield Record(wall_ns, time_ns, topic, payload)
        index += 1


def load_recording(path) -> list[Record]:
    """Every record of the file at ``path`` (``RecordingError`` if unreadable)."""
    with open(path, "rb") as f:
        return list(read_recording(f))
