"""MAVLink 2 signing (opt-in): key files and codec set-up.

A key file holds the 32-byte secret as 64 hex characters, as 32 raw bytes, or as a passphrase
whose SHA-256 is the key (MAVProxy's ``signing setup <passphrase>`` convention).
Incoming messages are parsed whatever their signature (pymavlink's ``allow_unsigned_callback``
returns True) and the endpoint looks at ``msg._signed``: only HEARTBEATs pass unsigned, unsigned
commands get DENIED, everything else unsigned is dropped, and telemetry keeps flowing (signed).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from autopilot.mavlink.codec import MAVLink

SIGNING_EPOCH_UNIX_S = 1_420_070_400  # 2015-01-01T00:00:00Z, MAVLink signing's time origin


class SigningKeyError(ValueError):
    pass


def load_key(path: str | os.PathLike[str]) -> bytes:
    """The 32-byte secret key from ``path`` (hex, raw or passphrase)."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise SigningKeyError(f"cannot read signing key {path}: {exc}") from exc
    text = raw.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    if len(raw) == 32:
        return raw
    if not text:
        raise SigningKeyError(f"signing key file {path} is empty")
    return hashlib.sha256(text).digest()


def signing_timestamp(unix_time_s: float) -> int:
    """Signing timestamp: 10 microsecond units since 2015-01-01."""
    return max(0, int((unix_time_s - SIGNING_EPOCH_UNIX_S) * 100_000))


def enable(mav: MAVLink, key: bytes, link_id: int, unix_time_s: float,
           sign_outgoing: bool) -> None:
    """Configure one codec object for signing (outgoing and/or incoming checks)."""
    if len(key) != 32:
        raise SigningKeyError("signing key must be 32 bytes")
    mav.signing.secret_key = key
    mav.signing.link_id = link_id & 0xFF
    mav.signing.timestamp = signing_timestamp(unix_time_s)
    mav.signing.sign_outgoing = sign_outgoing
    mav.signing.allow_unsigned_callback = lambda _mav, _msg_id: True
