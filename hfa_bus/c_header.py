"""Generate ``hfa_bus.h``: C99 encode/decode functions for every message.

The header writes each field byte by byte in little-endian order (doubles via
``memcpy`` to ``uint64_t``), so it needs neither packed structs nor a
little-endian CPU, and a device emits exactly the bytes of
:func:`hfa_bus.codec.encode`. Decode functions apply the same checks in the
same order as :func:`hfa_bus.codec.decode` and return the matching
``HFA_ERR_*`` code (``DecodeReason.c_code``).
"""

from __future__ import annotations

import enum
import re

from hfa_bus.codec import DecodeReason
from hfa_bus.messages import (
    HEADER_SIZE,
    LAYOUT_MAJOR,
    LAYOUT_MINOR,
    LAYOUT_VERSION,
    MAGIC,
    FieldSpec,
    MessageSpec,
    all_specs,
)

HEADER_NAME = "hfa_bus.h"


def snake(name: str) -> str:
    """``ActuatorCommand`` -> ``actuator_command``."""
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


def c_name(s: MessageSpec) -> str:
    """The C prefix of a message, e.g. ``hfa_sensors``."""
    return f"hfa_{snake(s.name)}"


def _put(f: FieldSpec, at: str, value: str) -> str:
    return f"hfa_put_{f.wire}({at}, {value});"


def _enums() -> list[type[enum.IntEnum] | type[enum.IntFlag]]:
    seen: list = []
    for s in all_specs():
        for f in s.fields:
            if f.enum is not None and f.enum not in seen:
                seen.append(f.enum)
    return seen


_PRELUDE = """\
static inline void hfa_put_u8(uint8_t *p, uint8_t v) { p[0] = v; }
static inline void hfa_put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8);
}
static inline void hfa_put_u32(uint8_t *p, uint32_t v)
{
    int i;
    for (i = 0; i < 4; ++i) p[i] = (uint8_t)(v >> (8 * i));
}
static inline void hfa_put_u64(uint8_t *p, uint64_t v)
{
    int i;
    for (i = 0; i < 8; ++i) p[i] = (uint8_t)(v >> (8 * i));
}
static inline void hfa_put_i64(uint8_t *p, int64_t v) { hfa_put_u64(p, (uint64_t)v); }
static inline void hfa_put_f64(uint8_t *p, double v)
{
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits); /* IEEE-754 binary64: NaN payloads kept */
    hfa_put_u64(p, bits);
}
static inline uint8_t hfa_get_u8(const uint8_t *p) { return p[0]; }
static inline uint16_t hfa_get_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}
static inline uint32_t hfa_get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16)
           | ((uint32_t)p[3] << 24);
}
static inline uint64_t hfa_get_u64(const uint8_t *p)
{
    return (uint64_t)hfa_get_u32(p) | ((uint64_t)hfa_get_u32(p + 4) << 32);
}
static inline int64_t hfa_get_i64(const uint8_t *p) { return (int64_t)hfa_get_u64(p); }
static inline double hfa_get_f64(const uint8_t *p)
{
    uint64_t bits = hfa_get_u64(p);
    double v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

static inline void hfa_put_header(uint8_t *buf, uint16_t type_id, uint64_t step, int64_t time_ns)
{
    memcpy(buf, HFA_MAGIC, 4);
    hfa_put_u16(buf + 4, HFA_LAYOUT_VERSION);
    hfa_put_u16(buf + 6, type_id);
    hfa_put_u64(buf + 8, step);
    hfa_put_i64(buf + 16, time_ns);
}

/* Checks length, magic and version; on HFA_OK fills the header fields (any may be NULL). */
static inline int hfa_decode_header(const uint8_t *buf, size_t len, uint16_t *type_id,
                                    uint64_t *step, int64_t *time_ns)
{
    uint16_t version;
    if (len < HFA_HEADER_SIZE) return HFA_ERR_TOO_SHORT;
    if (memcmp(buf, HFA_MAGIC, 4) != 0) return HFA_ERR_BAD_MAGIC;
    version = hfa_get_u16(buf + 4);
    if ((version >> 8) != HFA_LAYOUT_MAJOR@MINOR_CHECK@) return HFA_ERR_BAD_VERSION;
    if (type_id) *type_id = hfa_get_u16(buf + 6);
    if (step) *step = hfa_get_u64(buf + 8);
    if (time_ns) *time_ns = hfa_get_i64(buf + 16);
    return HFA_OK;
}

/* Length rule: exact size for our minor, at least the size for a newer minor. */
static inline int hfa_length_ok(const uint8_t *buf, size_t len, size_t size)
{
    if (len == size) return 1;
    return len > size && (hfa_get_u16(buf + 4) & 0xFFu) > HFA_LAYOUT_MINOR;
}
"""


def _struct(s: MessageSpec) -> list[str]:
    out = [f"/* {s.name}: {s.direction}. step = {s.step_meaning}. */", "typedef struct {"]
    for f in s.fields:
        extra = f" ({f.enum.__name__})" if f.enum is not None else ""
        out.append(f"    {f.c_type} {f.name}; /* {f.unit}{extra}: {f.meaning} */")
    out.append(f"}} {c_name(s)}_t;")
    return out


def _encode(s: MessageSpec) -> list[str]:
    n, up = c_name(s), c_name(s).upper()
    out = [f"/* Writes {up}_SIZE bytes; returns that size, or 0 if cap is too small. */",
           f"static inline size_t {n}_encode(const {n}_t *m, uint8_t *buf, size_t cap)", "{",
           f"    if (cap < {up}_SIZE) return 0;",
           f"    hfa_put_header(buf, {up}_TYPE, m->step, m->time_ns);"]
    out += [f"    {_put(f, f'buf + {f.offset}', f'm->{f.name}')}" for f in s.body]
    out += [f"    return {up}_SIZE;", "}"]
    return out


def _decode(s: MessageSpec) -> list[str]:
    n, up = c_name(s), c_name(s).upper()
    out = ["/* Returns HFA_OK and fills *m, or a negative HFA_ERR_* (then *m is unspecified). */",
           f"static inline int {n}_decode({n}_t *m, const uint8_t *buf, size_t len)", "{",
           "    uint16_t type_id = 0;",
           "    int rc = hfa_decode_header(buf, len, &type_id, &m->step, &m->time_ns);",
           "    if (rc != HFA_OK) return rc;",
           "    if (!hfa_known_type(type_id)) return HFA_ERR_UNKNOWN_TYPE;",
           f"    if (type_id != {up}_TYPE) return HFA_ERR_WRONG_TYPE;",
           f"    if (!hfa_length_ok(buf, len, {up}_SIZE)) return HFA_ERR_BAD_LENGTH;"]
    out += [f"    m->{f.name} = hfa_get_{f.wire}(buf + {f.offset});" for f in s.body]
    for f in s.body:
        if f.enum is not None and not issubclass(f.enum, enum.IntFlag):
            out.append(f"    if (!hfa_valid_{snake(f.enum.__name__)}(m->{f.name})) "
                       "return HFA_ERR_BAD_ENUM;")
    out += ["    return HFA_OK;", "}"]
    return out


def c_header() -> str:
    """The text of ``hfa_bus.h``."""
    specs = all_specs()
    lines = [
        "/* hfa_bus.h - HFA bus contract for C devices (C99, no allocation, any endianness).",
        " * Generated by `python -m hfa_bus c-header` from hfa_bus/messages.py; do not edit.",
        " * All multi-byte fields are little-endian on the wire; see docs/bus-contract.md. */",
        "#ifndef HFA_BUS_H",
        "#define HFA_BUS_H",
        "",
        "#include <stddef.h>",
        "#include <stdint.h>",
        "#include <string.h>",
        "",
        f'#define HFA_MAGIC "{MAGIC.decode()}"',
        f"#define HFA_LAYOUT_MAJOR {LAYOUT_MAJOR}u",
        f"#define HFA_LAYOUT_MINOR {LAYOUT_MINOR}u",
        f"#define HFA_LAYOUT_VERSION {LAYOUT_VERSION}u",
        f"#define HFA_HEADER_SIZE {HEADER_SIZE}u",
        "",
        "/* Decode results (same order as hfa_bus.codec.DecodeReason). */",
        "#define HFA_OK 0",
    ]
    lines += [f"#define HFA_ERR_{r.name} ({r.c_code})" for r in DecodeReason]
    lines.append("")
    for e in _enums():
        prefix = f"HFA_{snake(e.__name__).upper()}"
        lines.append(f"/* {e.__name__}{' (bit flags)' if issubclass(e, enum.IntFlag) else ''} */")
        flags = issubclass(e, enum.IntFlag)
        lines += [f"#define {prefix}_{m.name} {m.value:#x}u" if flags  # type: ignore[attr-defined]
                  else f"#define {prefix}_{m.name} {m.value}u" for m in e]
        if not issubclass(e, enum.IntFlag):
            checks = " || ".join(f"v == {m.value}u" for m in e)  # type: ignore[attr-defined]
            lines.append(f"static inline int hfa_valid_{snake(e.__name__)}(uint32_t v) "
                         f"{{ return {checks}; }}")
        lines.append("")
    for s in specs:
        up = c_name(s).upper()
        lines += [f"#define {up}_TYPE {s.type_id}u", f"#define {up}_SIZE {s.size}u"]
    known = " || ".join(f"t == {c_name(s).upper()}_TYPE" for s in specs)
    lines += ["", f"static inline int hfa_known_type(uint16_t t) {{ return {known}; }}", ""]
    minor_check = " || (version & 0xFFu) < HFA_LAYOUT_MINOR" if LAYOUT_MINOR else ""
    lines.append(_PRELUDE.replace("@MINOR_CHECK@", minor_check))
    for s in specs:
        lines += _struct(s) + [""] + _encode(s) + [""] + _decode(s) + [""]
    lines.append("#endif /* HFA_BUS_H */")
    return "\n".join(lines) + "\n"
