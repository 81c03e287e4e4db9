"""Binary codec for bus messages: ``encode(msg) -> bytes``, ``decode(bytes) -> msg``.

The layout of each message is derived from its definition in
:mod:`hfa_bus.messages` (``struct`` format ``"<4sHHQq"`` for the header plus one
character per body field). The codec is pure: no I/O, no clock, no threads.

Decoding is strict. A payload is rejected with :class:`DecodeError` whose
``reason`` says why, checked in this order: too short for a header, wrong magic,
wrong major version (or an older minor), unknown type id, not the expected type,
wrong length for the type, enum field out of range. A payload of a *newer*
minor version is accepted when it is at least as long as our layout; the
appended tail is ignored. :class:`DropCounter` wraps :func:`decode` for use
in receive loops: it never raises, it counts and logs (rate limited).
"""

from __future__ import annotations

import enum
import logging
import operator
import struct
import threading
import time
from collections.abc import Callable
from typing import Any, NamedTuple, TypeVar

import numpy as np

from hfa_bus.messages import (
    HEADER_SIZE,
    LAYOUT_MAJOR,
    LAYOUT_MINOR,
    LAYOUT_VERSION,
    MAGIC,
    MessageSpec,
    all_specs,
)

T = TypeVar("T")
_HEADER = struct.Struct("<4sHHQq")


class DecodeReason(enum.Enum):
    """Why a payload was rejected. ``c_code`` is the matching ``HFA_ERR_*`` in the C header."""

    TOO_SHORT = "too_short"
    BAD_MAGIC = "bad_magic"
    BAD_VERSION = "bad_version"
    UNKNOWN_TYPE = "unknown_type"
    WRONG_TYPE = "wrong_type"
    BAD_LENGTH = "bad_length"
    BAD_ENUM = "bad_enum"
    INTERNAL = "internal"
    """Not a payload fault: the decoder raised something else (a bug), counted all the same."""

    @property
    def c_code(self) -> int:
        return -(list(DecodeReason).index(self) + 1)


class DecodeError(ValueError):
    """A payload that is not a valid message; ``reason`` is a :class:`DecodeReason`."""

    def __init__(self, reason: DecodeReason, detail: str = "") -> None:
        super().__init__(f"{reason.value}: {detail}" if detail else reason.value)
        self.reason = reason
        self.detail = detail


class EncodeError(ValueError):
    """A message whose values do not fit its wire types (e.g. a negative step)."""


class Header(NamedTuple):
    """The fixed 24-byte header common to all messages."""

    version: int
    type_id: int
    step: int
    time_ns: int


class _Layout:
    """Precomputed struct and conversions for one message type."""

    def __init__(self, s: MessageSpec) -> None:
        self.spec = s
        self.struct = struct.Struct("<4sHHQq" + "".join(f.struct_char for f in s.body))
        assert self.struct.size == s.size
        names = [f.name for f in s.fields]
        self.getter = operator.attrgetter(*names)
        # (index into the unpacked values, value -> member lookup) for enum fields; a dict
        # lookup is ~10x cheaper than calling the enum class. Flags accept any bits.
        self.enums = [(i + 3, _lookup(f.enum)) for i, f in enumerate(s.fields)
                      if f.enum is not None]


def _lookup(enum_cls: type) -> Callable[[int], Any]:
    if issubclass(enum_cls, enum.IntFlag):
        return enum_cls
    members = {m.value: m for m in enum_cls}  # type: ignore[attr-defined]

    def member(value: int) -> Any:
        try:
            return members[value]
        except KeyError:
            raise ValueError(value) from None

    return member


_BY_CLASS: dict[type, _Layout] = {}
_BY_TYPE: dict[int, _Layout] = {}
for _s in all_specs():
    _BY_CLASS[_s.cls] = _BY_TYPE[_s.type_id] = _Layout(_s)


def encode(msg: Any) -> bytes:
    """Pack ``msg`` (an instance of a message class) into its wire bytes.

    Raises
    ------
    EncodeError
        A value does not fit its wire type (negative or too large integer, non-number).
    KeyError
        ``msg`` is not a registered message.
    """
    layout = _BY_CLASS.get(type(msg))
    if layout is None:
        raise KeyError(f"{type(msg).__name__} is not a bus message")
    try:
        return layout.struct.pack(MAGIC, LAYOUT_VERSION, layout.spec.type_id, *layout.getter(msg))
    except struct.error as exc:
        raise EncodeError(f"{layout.spec.name}: {exc}") from exc


def decode_header(data: bytes | bytearray | memoryview) -> Header:
    """Check magic and major version and return the header, without looking at the body."""
    if len(data) < HEADER_SIZE:
        raise DecodeError(DecodeReason.TOO_SHORT, f"{len(data)} bytes < header {HEADER_SIZE}")
    magic, version, type_id, step, time_ns = _HEADER.unpack_from(data)
    if magic != MAGIC:
        raise DecodeError(DecodeReason.BAD_MAGIC, f"{bytes(magic)!r} != {MAGIC!r}")
    major, minor = divmod(version, 256)
    if major != LAYOUT_MAJOR or minor < LAYOUT_MINOR:
        raise DecodeError(DecodeReason.BAD_VERSION,
                          f"{major}.{minor}, expected {LAYOUT_MAJOR}.{LAYOUT_MINOR}+")
    return Header(version, type_id, step, time_ns)


def decode(data: bytes | bytearray | memoryview, expected: type[T] | None = None) -> T:
    """Unpack wire bytes into a message instance.

    Parameters
    ----------
    data
        The payload.
    expected
        If given, the message class the payload must be (``WRONG_TYPE`` otherwise).

    Raises
    ------
    DecodeError
        With ``reason`` set; see the module docstring for the order of checks.
    """
    header = decode_header(data)
    layout = _layout_for(header, expected)
    _check_length(data, header, layout)
    values = _with_members(layout.struct.unpack_from(data), layout)
    return layout.spec.cls(*values[3:])


def _layout_for(header: Header, expected: type | None) -> _Layout:
    """The layout of ``header``'s type (UNKNOWN_TYPE / WRONG_TYPE otherwise)."""
    layout = _BY_TYPE.get(header.type_id)
    if layout is None:
        raise DecodeError(DecodeReason.UNKNOWN_TYPE, f"type id {header.type_id}")
    if expected is not None and layout.spec.cls is not expected:
        raise DecodeError(DecodeReason.WRONG_TYPE,
                          f"{layout.spec.name}, expected {expected.__name__}")
    return layout


def _check_length(data, header: Header, layout: _Layout) -> None:
    size = layout.struct.size
    newer_minor = header.version % 256 > LAYOUT_MINOR
    if len(data) != size and not (newer_minor and len(data) > size):
        raise DecodeError(DecodeReason.BAD_LENGTH,
                          f"{layout.spec.name} is {size} bytes, got {len(data)}")


def _with_members(values: tuple, layout: _Layout):
    """Unpacked ``values`` with enum fields as members (BAD_ENUM if out of range)."""
    if not layout.enums:
        return values
    values = list(values)
    for i, to_member in layout.enums:
        try:
            values[i] = to_member(values[i])
        except ValueError as exc:
            raise DecodeError(DecodeReason.BAD_ENUM,
                              f"{layout.spec.fields[i - 3].name}={values[i]}") from exc
    return values


class FloatView(NamedTuple):
    """A message decoded by :func:`decode_floats`: header, the fields before the float64 run
    (enums as members), and the run itself as a read-only float64 array."""

    header: Header
    head: tuple
    floats: Any  # numpy.ndarray, shape (n,)


class _FloatLayout:
    """The body of a message split into leading fields and its trailing run of float64."""

    def __init__(self, layout: _Layout) -> None:
        chars = "".join(f.struct_char for f in layout.spec.body)
        self.n_floats = len(chars) - len(chars.rstrip("d"))
        self.n_head = len(chars) - self.n_floats
        self.head = struct.Struct("<4sHHQq" + chars[:self.n_head])
        self.layout = layout
        self.enums = layout.enums  # enum fields are never float64: all in the head


_FLOAT_LAYOUTS: dict[type, _FloatLayout] = {}
_F8 = np.dtype("<f8")


def _float_layout(cls: type) -> _FloatLayout:
    fl = _FLOAT_LAYOUTS.get(cls)
    if fl is None:
        layout = _BY_CLASS.get(cls)
        if layout is None:
            raise KeyError(f"{cls.__name__} is not a bus message")
        fl = _FLOAT_LAYOUTS[cls] = _FloatLayout(layout)
    return fl


def encode_floats(cls: type, step: int, time_ns: int, head: tuple, floats) -> bytes:
    """The wire bytes of a ``cls`` message from its leading body fields ``head`` and its
    trailing float64 fields as one array: byte for byte what :func:`encode` gives for the
    same values, without building the message object (the plant's per-step messages)."""
    fl = _FLOAT_LAYOUTS.get(cls) or _float_layout(cls)
    arr = floats if type(floats) is np.ndarray and floats.dtype == _F8 else np.asarray(
        floats, dtype=_F8)
    if arr.size != fl.n_floats or len(head) != fl.n_head:
        raise EncodeError(f"{cls.__name__}: {len(head)} + {arr.size} values, expected "
                          f"{fl.n_head} + {fl.n_floats}")
    try:
        return fl.head.pack(MAGIC, LAYOUT_VERSION, fl.layout.spec.type_id, step, time_ns,
                            *head) + arr.tobytes()
    except struct.error as exc:
        raise EncodeError(f"{cls.__name__}: {exc}") from exc


def decode_floats(data: bytes | bytearray | memoryview, cls: type) -> FloatView:
    """Decode a ``cls`` payload with the checks of :func:`decode`, returning its trailing
    float64 fields as an array instead of a message object (the autopilot's per-step
    sensor messages). Raises :class:`DecodeError` exactly where :func:`decode` would."""
    fl = _FLOAT_LAYOUTS.get(cls) or _float_layout(cls)
    header = decode_header(data)
    _layout_for(header, cls)
    _check_length(data, header, fl.layout)
    values = _with_members(fl.head.unpack_from(data), fl.layout)
    floats = np.frombuffer(data, dtype="<f8", count=fl.n_floats, offset=fl.head.size)
    return FloatView(header, tuple(values[5:]), floats)


class DropCounter:
    """Decode without ever raising: count rejected payloads per reason and log them.

    Meant for receive callbacks and control loops. The first drop is logged at
    once; later drops at most once per ``log_interval_s`` (with the number
    suppressed), so a flood of garbage cannot flood the log. Thread safe.

    Parameters
    ----------
    name
        Shown in log lines (e.g. the key expression).
    log_interval_s
        Minimum wall time between two log lines.
    clock
        Monotonic clock in seconds (injected for tests).
    logger
        Where to log (``logging.getLogger("hfa_bus")`` by default).
    """

    def __init__(self, name: str = "", *, log_interval_s: float = 5.0,
                 clock: Callable[[], float] = time.monotonic,
                 logger: logging.Logger | None = None) -> None:
        self.name = name
        self._interval = log_interval_s
        self._clock = clock
        self._log = logger or logging.getLogger("hfa_bus")
        self._lock = threading.Lock()
        self._counts: dict[DecodeReason, int] = dict.fromkeys(DecodeReason, 0)
        self._last_log = -float("inf")
        self._suppressed = 0
        self.accepted = 0
        """Payloads decoded successfully."""

    def decode_floats(self, data: Any, cls: type) -> FloatView | None:
        """``decode_floats(data, cls)``, or ``None`` (counted and logged) if rejected."""
        return self._guarded(decode_floats, data, cls)

    def decode(self, data: Any, expected: type[T] | None = None) -> T | None:
        """``decode(data, expected)``, or ``None`` (counted and logged) if rejected."""
        return self._guarded(decode, data, expected)

    def _guarded(self, decoder: Callable[..., Any], data: Any, arg: Any) -> Any:
        try:
            msg = decoder(data, arg)
        except DecodeError as exc:
            self.count(exc.reason, exc.detail)
            return None
        except Exception as exc:  # noqa: BLE001 - a receive loop must never die on a payload
            self.count(DecodeReason.INTERNAL, repr(exc))
            return None
        with self._lock:
            self.accepted += 1
        return msg

    def count(self, reason: DecodeReason, detail: str = "") -> None:
        """Record one drop (also usable for drops decided by the caller)."""
        with self._lock:
            self._counts[reason] += 1
            now = self._clock()
            if now - self._last_log < self._interval:
                self._suppressed += 1
                return
            suppressed, self._suppressed, self._last_log = self._suppressed, 0, now
        more = f" (+{suppressed} more drops since last report)" if suppressed else ""
        self._log.warning("hfa_bus: dropped payload on %s: %s %s%s",
                          self.name or "?", reason.value, detail, more)

    @property
    def counts(self) -> dict[DecodeReason, int]:
        """A copy of the drop counts per reason (every reason present, maybe 0)."""
        with self._lock:
            return dict(self._counts)

    @property
    def total(self) -> int:
        """All drops so far."""
        with self._lock:
            return sum(self._counts.values())

    def summary(self) -> str:
        """One line: ``<name>: 12 accepted, 3 rejected (bad_magic 2, too_short 1)``."""
        with self._lock:
            counts = {r.value: n for r, n in self._counts.items() if n}
            accepted = self.accepted
        rejected = sum(counts.values())
        detail = f" ({', '.join(f'{r} {n}' for r, n in counts.items())})" if counts else ""
        return f"{self.name or '?'}: {accepted} accepted, {rejected} rejected{detail}"
