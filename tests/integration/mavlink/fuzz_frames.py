"""Seeded generator of random and mutated MAVLink 2 frames for robustness tests and benches."""

from __future__ import annotations

import random
import struct
from collections.abc import Iterator

from pymavlink.generator.mavcrc import x25crc

from autopilot.mavlink.codec import mavlink, new_mavlink, pack


def valid_random_frame(rng: random.Random, msg_ids: list[int]) -> bytes:
    """A MAVLink 2 frame with a correct CRC for a random message id and a random payload."""
    msg_id = rng.choice(msg_ids)
    cls = mavlink.mavlink_map[msg_id]
    plen = rng.randint(1, 255)  # longer or shorter than the real payload: both must be safe
    payload = bytes(rng.getrandbits(8) for _ in range(plen))
    header = struct.pack("<BBBBBBBHB", 253, plen, 0, 0, rng.getrandbits(8), rng.getrandbits(8),
                         rng.getrandbits(8), msg_id & 0xFFFF, msg_id >> 16)
    crc = x25crc(header[1:] + payload)
    crc.accumulate(struct.pack("B", cls.crc_extra))
    return header + payload + struct.pack("<H", crc.crc)


def recrc(frame: bytes) -> bytes:
    """``frame`` (MAVLink 2, unsigned) with its CRC recomputed, so a mutated payload decodes."""
    plen = frame[1]
    msg_id = frame[7] | frame[8] << 8 | frame[9] << 16
    cls = mavlink.mavlink_map.get(msg_id)
    if cls is None or len(frame) < 10 + plen:
        return frame
    body = frame[: 10 + plen]
    crc = x25crc(body[1:])
    crc.accumulate(struct.pack("B", cls.crc_extra))
    return body + struct.pack("<H", crc.crc)


def templates(target_system: int) -> list[bytes]:
    tx = new_mavlink(255, 190)
    ts = target_system
    msgs = [
        mavlink.MAVLink_command_long_message(ts, 1, 178, 0, 0, 22, 0, 0, 0, 0, 0),
        mavlink.MAVLink_command_long_message(ts, 0, 31010, 0, 0, 0, 0, 0, 0, 0, 0),
        mavlink.MAVLink_command_int_message(ts, 1, 0, 43000, 0, 0, 0, 21, 0, 0, 0, 0, 0),
        mavlink.MAVLink_param_set_message(ts, 1, b"AS_MAX", 29.0, 9),
        mavlink.MAVLink_param_request_read_message(ts, 1, b"AS_MIN", -1),
        mavlink.MAVLink_set_mode_message(ts, 1, 15),
        mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3),
        mavlink.MAVLink_timesync_message(0, 5),
        mavlink.MAVLink_file_transfer_protocol_message(0, ts, 1, [0] * 251),
    ]
    return [pack(tx, m) for m in msgs]


def frames(seed: int, n: int, target_system: int) -> Iterator[bytes]:
    """``n`` frames: 30 % valid-CRC random content, 30 % templates with mutated payload and a
    correct CRC (they reach the handlers with absurd values), 25 % corrupted templates, 15 %
    noise."""
    rng = random.Random(seed)
    ids = sorted(mavlink.mavlink_map)
    base = templates(target_system)
    for _ in range(n):
        r = rng.random()
        if r < 0.30:
            yield valid_random_frame(rng, ids)
        elif r < 0.60:
            f = bytearray(rng.choice(base))
            for _ in range(rng.randint(1, 4)):
                f[rng.randrange(10, 10 + f[1])] = rng.getrandbits(8)
            yield recrc(bytes(f))
        elif r < 0.85:
            f = bytearray(rng.choice(base))
            for _ in range(rng.randint(1, 3)):
                f[rng.randrange(len(f))] = rng.getrandbits(8)
            if rng.random() < 0.2:
                f = f[: rng.randint(1, len(f))]
            yield bytes(f)
        else:
            yield bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 280)))
