"""MAVLink 2 signing for the ground tools: the key file.

A key file holds the 32-byte secret as 64 hex digits, as 32 raw bytes, or as a passphrase
whose SHA-256 is the key (what MAVProxy's ``signing key <passphrase>`` uses). These are the
autopilot's rules for ``--signing-key`` (``autopilot/mavlink/signing.py``): this package
imports nothing from the autopilot, and a test holds the two readers to the same answers.

Error messages name the file, never its content: a key must not end up in a terminal
scroll-back or a CI log.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

KEY_FILE_MAX_BYTES = 4096
"""Longest key file read: a passphrase longer than this is a wrong file, not a key."""


class SigningKeyError(ValueError):
    """A key file that cannot be used (the message says why, without its content)."""


def load_key(path: str | os.PathLike[str]) -> bytes:
    """The 32-byte secret key in the file at ``path`` (hex, raw or passphrase)."""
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
