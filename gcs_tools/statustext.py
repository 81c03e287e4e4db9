"""Chunked STATUSTEXT (MAVLink 2): the pieces of one long text joined back into one message.

An autopilot sends a text longer than the 50-byte field as chunks that share a nonzero
``id``, numbered by ``chunk_seq`` from 0; the last chunk is the one whose text ends before
the 50th byte (a NUL, which pymavlink strips: it decodes shorter). A text with ``id`` 0 is
whole. :class:`TextAssembler` is pure (the caller passes the time), so the link, the tlog
reader and the test client share it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from gcs_tools.protocol import text_of

CHUNK_BYTES = 50
CHUNK_WAIT_S = 2.0
"""A text whose chunks stop coming is given as far as it got after this long."""
MAX_OPEN = 16
"""Texts being joined at once (per assembler); the oldest is given up beyond."""
GAP = " [...]"
"""Stands for chunks that never came."""


@dataclass
class _Open:
    started_s: float
    first: object  # the first chunk received: its message carries the joined text out
    chunks: dict[int, str] = field(default_factory=dict)
    last_seq: int | None = None


class TextAssembler:
    """``feed(msg, now_s)`` returns the messages to show now: ``msg`` itself unless it is
    a chunk; the joined STATUSTEXT (one message, ``text`` the whole) once its last chunk
    has come; before them, texts left incomplete for ``CHUNK_WAIT_S``. ``flush()`` gives
    what is still open (the end of a log)."""

    def __init__(self) -> None:
        self._open: dict[tuple[int, int, int], _Open] = {}

    def feed(self, msg, now_s: float) -> list:
        out = [self._joined(k) for k, o in list(self._open.items())
               if now_s - o.started_s >= CHUNK_WAIT_S]
        if msg.get_type() != "STATUSTEXT" or not getattr(msg, "id", 0):
            return [*out, msg]
        key = (msg.get_srcSystem(), msg.get_srcComponent(), int(msg.id))
        if key not in self._open and len(self._open) >= MAX_OPEN:
            out.append(self._joined(min(self._open, key=lambda k: self._open[k].started_s)))
        o = self._open.setdefault(key, _Open(now_s, msg))
        text = text_of(msg.text)
        seq = int(msg.chunk_seq)
        o.chunks[seq] = text
        if len(text.encode("ascii", "replace")) < CHUNK_BYTES:
            o.last_seq = seq if o.last_seq is None else min(o.last_seq, seq)
        if o.last_seq is not None and all(i in o.chunks for i in range(o.last_seq + 1)):
            out.append(self._joined(key))
        return out

    def flush(self) -> list:
        return [self._joined(k) for k in list(self._open)]

    def _joined(self, key) -> object:
        o = self._open.pop(key)
        end = o.last_seq if o.last_seq is not None else max(o.chunks)
        text = "".join(o.chunks.get(i, GAP) for i in range(end + 1))
        if o.last_seq is None:
            text += GAP
        o.first.text = text
        return o.first
