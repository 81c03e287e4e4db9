"""Flood a MAVLink endpoint with frames as fast as it takes them, losing none on the way.

No sleeps: frames go out in batches, and each batch ends with a TIMESYNC request carrying a
tag of ours. The endpoint answers requests in the order they arrive on a link, so its answer
to the tag says that the whole batch has been read and handled. Over UDP that also keeps the
batches within the socket's receive buffer (a datagram that does not fit is dropped by the
kernel, unseen: it would not have been fuzzing anything); over TCP the stream's own flow
control does, and the one tag at the end confirms the lot.
"""

from __future__ import annotations

import select
import socket
import time
from collections.abc import Sequence
from dataclasses import dataclass

from autopilot.mavlink.codec import mavlink, new_mavlink, pack

TAG_BASE = 0x4846_4153_0000_0000  # "HFAS": far from any ts1 in the fuzz templates
FILLER = bytes(300)
"""Sent before each tag: no start byte in it, and longer than any frame, so it completes
whatever truncated frame the parser is still waiting on (which would swallow the tag)."""
_TIMESYNC_ID = mavlink.MAVLINK_MSG_ID_TIMESYNC.to_bytes(3, "little")


@dataclass
class FloodResult:
    frames: int = 0
    batches: int = 0
    resyncs: int = 0
    """TIMESYNC tags sent again (the first was swallowed by a truncated frame before it)."""
    seconds: float = 0.0


def _sync_frame(tx, tag: int) -> bytes:
    return pack(tx, mavlink.MAVLink_timesync_message(0, tag))


def _answers(rx, data: bytes) -> list[int]:
    """ts1 of every TIMESYNC answer (tc1 != 0) in ``data``."""
    out = []
    try:
        msgs = rx.parse_buffer(data) or []
    except Exception:  # noqa: BLE001 - telemetry we do not care about may be cut
        rx.buf, rx.buf_index = bytearray(), 0
        return out
    for m in msgs:
        if m.get_type() == "TIMESYNC" and m.tc1 != 0:
            out.append(m.ts1)
    return out


def flood_udp(sock: socket.socket, addr: tuple[str, int], frames: Sequence[bytes], *,
              batch: int = 1000, tag: int = 0, answer_timeout_s: float = 2.0,
              max_resyncs_per_batch: int = 10) -> FloodResult:
    """Send ``frames`` (one datagram each) to ``addr`` in tagged batches (see the module)."""
    tx, rx = new_mavlink(254, 191), new_mavlink(254, 191)
    sock.setblocking(True)
    res = FloodResult()
    t0 = time.monotonic()
    for start in range(0, len(frames), batch):
        for f in frames[start:start + batch]:
            sock.sendto(f, addr)
        res.frames += min(batch, len(frames) - start)
        want = TAG_BASE + (tag << 24) + res.batches
        res.batches += 1
        for _attempt in range(max_resyncs_per_batch + 1):
            sock.sendto(FILLER, addr)
            sock.sendto(_sync_frame(tx, want), addr)
            if _wait_udp_answer(sock, rx, want, answer_timeout_s):
                break
            res.resyncs += 1
        else:
            raise AssertionError(f"no TIMESYNC answer to batch {res.batches} from {addr} "
                                 f"after {max_resyncs_per_batch + 1} tries")
    res.seconds = time.monotonic() - t0
    return res


def _wait_udp_answer(sock: socket.socket, rx, want: int, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while (left := deadline - time.monotonic()) > 0:
        r, _, _ = select.select([sock], [], [], left)
        if not r:
            return False
        data = sock.recv(65535)
        # Only TIMESYNC frames are parsed: the link also pushes its telemetry here.
        if data[:1] == b"\xfd" and data[7:10] == _TIMESYNC_ID and want in _answers(rx, data):
            return True
    return False


def flood_tcp(sock: socket.socket, frames: Sequence[bytes], *, tag: int = 0,
              chunk_bytes: int = 16384, answer_timeout_s: float = 30.0) -> FloodResult:
    """Stream ``frames`` over a connected TCP socket, reading what comes back meanwhile (a
    client that does not read gets dropped by the server), then wait for one tag's answer."""
    tx, rx = new_mavlink(254, 191), new_mavlink(254, 191)
    res = FloodResult(frames=len(frames), batches=1)
    want = TAG_BASE + (tag << 24)
    stream = b"".join(frames) + FILLER + _sync_frame(tx, want)
    sock.setblocking(False)
    sent = 0
    t0 = time.monotonic()
    deadline = None
    while True:
        writers = [sock] if sent < len(stream) else []
        if not writers and deadline is None:
            deadline = time.monotonic() + answer_timeout_s
        if deadline is not None and time.monotonic() > deadline:
            # the tag may have been swallowed by a truncated frame just before it: again
            if res.resyncs >= 10:
                raise AssertionError("no TIMESYNC answer at the end of the TCP stream")
            res.resyncs += 1
            stream += FILLER + _sync_frame(tx, want)
            deadline = None
            continue
        r, w, _ = select.select([sock], writers, [], 0.5)
        if w:
            try:
                sent += sock.send(stream[sent:sent + chunk_bytes])
            except BlockingIOError:
                pass
        if r:
            data = sock.recv(1 << 16)
            if not data:
                raise AssertionError("the server closed the TCP connection during the flood")
            if want in _answers(rx, data):
                break
    sock.setblocking(True)
    res.seconds = time.monotonic() - t0
    return res
