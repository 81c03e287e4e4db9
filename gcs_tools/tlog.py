"""The .tlog format (pure): records of an 8-byte big-endian Unix time in microseconds followed by
one raw MAVLink frame, as MAVProxy and pymavlink write and read them.

:func:`records` splits a tlog into (time, frame) using the frame lengths of MAVLink 1 (0xFE) and
MAVLink 2 (0xFD, plus 13 signature bytes when the SIGNED incompat flag is set); :func:`read`
decodes the frames with the ardupilotmega dialect and skips what does not parse.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator

from gcs_tools.protocol import mavlink

_STAMP = struct.Struct(">Q")
MAGIC_V1 = 0xFE
MAGIC_V2 = 0xFD
SIGNATURE_LEN = 13


def record(frame: bytes, unix_time_s: float) -> bytes:
    return _STAMP.pack(max(0, int(round(unix_time_s * 1e6)))) + frame


def frame_length(buf: bytes, offset: int) -> int | None:
    """Length of the frame starting at ``offset``, or None if no frame starts there."""
    if offset + 3 > len(buf):
        return None
    magic, payload_len = buf[offset], buf[offset + 1]
    if magic == MAGIC_V1:
        return 6 + payload_len + 2
    if magic == MAGIC_V2:
        signed = buf[offset + 2] & mavlink.MAVLINK_IFLAG_SIGNED
        return 10 + payload_len + 2 + (SIGNATURE_LEN if signed else 0)
    return None


def records(data: bytes) -> Iterator[tuple[float, bytes]]:
    """(unix time s, frame) for each record; stops at the first record that is not a frame."""
    i = 0
    while i + _STAMP.size < len(data):
        (usec,) = _STAMP.unpack_from(data, i)
        n = frame_length(data, i + _STAMP.size)
        if n is None or i + _STAMP.size + n > len(data):
            return
        yield usec / 1e6, data[i + _STAMP.size:i + _STAMP.size + n]
        i += _STAMP.size + n


def _codec():
    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    return mav


def read(data: bytes) -> list[tuple[float, object]]:
    """(unix time s, decoded message) for every record that parses."""
    out = []
    mav = _codec()
    for t, frame in records(data):
        try:
            msgs = mav.parse_buffer(frame) or []
        except Exception:  # noqa: BLE001 - a corrupt record is skipped, not fatal
            mav = _codec()
            continue
        out.extend((t, m) for m in msgs if m.get_type() != "BAD_DATA")
    return out
