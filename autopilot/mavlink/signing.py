"""MAVLink 2 signing (opt-in): key files and codec set-up.

A key file holds the 32-byte secret as 64 hex characters, as 32 raw bytes, or as a passphrase
whose SHA-256 is the key (MAVProxy's ``signing key <passphrase>`` convention).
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


KEY_FILE_MAX_BYTES = 4096
"""Longest key file read: a passphrase longer than this is a wrong file, not a key."""


def load_key(path: str | os.PathLike[str]) -> bytes:
    """The 32-byte secret key from ``path`` (hex, raw or passphrase).

    The same rules as the ground tools' ``gcs_tools.signing.load_key`` (a test holds the two
    to the same answers). Messages name the file, never its content.
    """
    p = Path(path)
    try:
        if p.stat().st_size > KEY_FILE_MAX_BYTES:
            raise SigningKeyError(f"signing key file {path} is larger than "
                                  f"{KEY_FILE_MAX_BYTES} bytes: not a key file")
        raw = p.read_bytes()
    except OSError as exc:
        raise SigningKeyError(f"cannot read signing key {path}: {exc.strerror or exc}") from None
    text = raw.strip()
    if len(text) == 64:
        try:
            key = bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            key = None
        if key is not None:
            return _usable(key, path)
    if len(raw) == 32:
        return _usable(raw, path)
    if not text:
        raise SigningKeyError(f"signing key file {path} is empty")
    return hashlib.sha256(text).digest()


def _usable(key: bytes, path) -> bytes:
    # MAVProxy's `signing remove` and ArduPilot take an all-zero key to mean "no signing".
    if not any(key):
        raise SigningKeyError(f"signing key in {path} is all zeros (that means no signing)")
    return key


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
