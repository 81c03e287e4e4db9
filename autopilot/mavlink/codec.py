"""The codec boundary: pymavlink's generated ardupilotmega dialect used as a pure codec.

``MAVLink(file=None)`` packs and parses bytes with no sockets and no ``mavutil`` globals. One
instance per direction and per peer keeps sequence numbers, parser state and signing state apart.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

MAVLink = mavlink.MAVLink
MAVLinkMessage = mavlink.MAVLink_message

STATUSTEXT_MAX_BYTES = 50
STATUSTEXT_MAX_CHUNKS = 5
"""A longer text goes out in MAVLink 2 chunks (STATUSTEXT ``id``, ``chunk_seq``), at most
these many (250 bytes: every reason the autopilot gives fits)."""
NAMED_VALUE_MAX_CHARS = 10
PARAM_ID_MAX_CHARS = 16


def new_mavlink(system_id: int, component_id: int) -> MAVLink:
    """A MAVLink 2 codec object that tolerates garbage (bad bytes become BAD_DATA)."""
    mav = MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    mav.robust_parsing = True
    return mav


def pack(mav: MAVLink, msg: MAVLinkMessage) -> bytes:
    """Serialize ``msg`` with ``mav``'s sequence number (and signature when signing is on)."""
    buf = msg.pack(mav)
    mav.seq = (mav.seq + 1) % 256
    mav.total_packets_sent += 1
    mav.total_bytes_sent += len(buf)
    return bytes(buf)


def parse(mav: MAVLink, data: bytes) -> tuple[list[MAVLinkMessage], int]:
    """Every complete message in ``data`` (after earlier partial input), and a count of errors.

    Untrusted bytes: pymavlink raises on some corrupt input even with robust parsing, so each
    step is guarded and the parser is reset after an exception instead of losing the link.
    """
    out: list[MAVLinkMessage] = []
    errors = 0
    chunk: bytes = data
    for _ in range(len(data) + 2):  # each call consumes at least one byte or returns None
        try:
            m = mav.parse_char(chunk)
        except Exception:  # noqa: BLE001 - untrusted input boundary: any parser failure
            errors += 1
            mav.buf = bytearray()  # drop the rest of this datagram, keep the link
            mav.buf_index = 0
            mav.expected_length = mavlink.HEADER_LEN_V1 + 2
            break
        chunk = b""
        if m is None:
            break
        if m.get_type() == "BAD_DATA":
            errors += 1
        else:
            out.append(m)
    return out, errors


def text_field(value: object) -> str:
    """A char[] field as str (pymavlink gives str or bytes, NUL-padded)."""
    if isinstance(value, bytes | bytearray):
        value = bytes(value).split(b"\0", 1)[0].decode("ascii", "replace")
    return str(value).split("\0", 1)[0]


def clamp_int(value: float, lo: int, hi: int, default: int = 0) -> int:
    """``round(value)`` clamped to [lo, hi]; non-finite gives ``default`` (never raises)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return default
    if not math.isfinite(v):
        return default
    return int(min(hi, max(lo, round(v))))


def finite(value: float, default: float = 0.0) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return default
    return v if math.isfinite(v) else default
