"""The generated C header encodes and decodes byte for byte like the Python codec.

A small C program (generated here from the same definitions, compiled with gcc
in a temporary directory) reads commands on stdin:

- ``D <type> <hex>``: decode the payload as message ``<type>``, print
  ``OK <field bits...> <re-encoded hex>`` or ``ERR <code>``;
- ``E <type> <field bits...>``: fill the struct from raw field bits, encode,
  print ``OK <hex>``.

Field values travel as 64-bit hex bit patterns, so NaN payloads are compared exactly.
"""

from __future__ import annotations

import random
import shutil
import struct
import subprocess

import pytest

from hfa_bus import DecodeReason, decode, encode
from hfa_bus.c_header import c_header, c_name
from hfa_bus.codec import decode_header
from hfa_bus.messages import MessageSpec, all_specs, spec
from tests.unit.bus.conftest import random_message
from tests.unit.bus.test_codec import BAD_PAYLOADS

pytestmark = pytest.mark.integration


def _case(s: MessageSpec) -> str:
    n, up = c_name(s), c_name(s).upper()
    dump = "\n".join(
        f'            {{ uint64_t b; double d = m.{f.name}; memcpy(&b, &d, 8); '
        f'printf(" %016llx", (unsigned long long)b); }}' if f.is_float else
        f'            printf(" %016llx", (unsigned long long)m.{f.name});'
        for f in s.fields)
    fill = "\n".join(
        f'            {{ double d; memcpy(&d, &v[{i}], 8); m.{f.name} = d; }}' if f.is_float
        else f'            m.{f.name} = ({f.c_type})v[{i}];'
        for i, f in enumerate(s.fields))
    return f"""
    case {up}_TYPE: {{
        {n}_t m;
        memset(&m, 0, sizeof m);
        if (op == 'D') {{
            int rc = {n}_decode(&m, buf, len);
            if (rc != HFA_OK) {{ printf("ERR %d\\n", rc); break; }}
            printf("OK");
{dump}
            n_out = {n}_encode(&m, out, sizeof out);
        }} else {{
            if (nv != {len(s.fields)}) {{ printf("BADARGS\\n"); break; }}
{fill}
            printf("OK");
            n_out = {n}_encode(&m, out, sizeof out);
        }}
        printf(" ");
        for (i = 0; i < n_out; ++i) printf("%02x", out[i]);
        printf("\\n");
        break;
    }}"""


def c_program() -> str:
    cases = "".join(_case(s) for s in all_specs())
    max_fields = max(len(s.fields) for s in all_specs())  # sized from the definitions
    max_bytes = max(s.size for s in all_specs())
    return f"""#include <stdio.h>
#include <stdlib.h>
#include "hfa_bus.h"

int main(void)
{{
    static char line[{32 * max_fields + 4 * max_bytes}];
    while (fgets(line, sizeof line, stdin)) {{
        uint8_t buf[{max_bytes + 64}], out[{max_bytes + 64}];
        uint64_t v[{max_fields}];
        size_t len = 0, nv = 0, i, n_out = 0;
        char op = line[0], *p = line + 2, *end;
        unsigned long type = strtoul(p, &end, 10);
        p = end;
        while (*p == ' ') ++p;
        if (op == 'D') {{
            while (p[0] && p[0] != '\\n' && p[1]) {{
                char hex[3] = {{ p[0], p[1], 0 }};
                buf[len++] = (uint8_t)strtoul(hex, NULL, 16);
                p += 2;
            }}
        }} else {{
            while (*p && *p != '\\n') {{
                v[nv++] = strtoull(p, &end, 16);
                p = end;
                while (*p == ' ') ++p;
            }}
        }}
        switch (type) {{{cases}
        default: printf("BADTYPE\\n");
        }}
        fflush(stdout);
    }}
    return 0;
}}
"""


def field_bits(msg) -> list[int]:
    out = []
    for f in spec(msg).fields:
        v = getattr(msg, f.name)
        out.append(struct.unpack("<Q", struct.pack("<d", v))[0] if f.is_float
                   else int(v) & (2**64 - 1))
    return out


@pytest.fixture(scope="module")
def c_codec(tmp_path_factory):
    gcc = shutil.which("gcc")
    assert gcc, "gcc is required for the C round-trip test"
    d = tmp_path_factory.mktemp("c_codec")
    (d / "hfa_bus.h").write_text(c_header())
    (d / "main.c").write_text(c_program())
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wconversion"]
    subprocess.run([gcc, *flags, "-o", str(d / "c_codec"), str(d / "main.c")], check=True,
                   capture_output=True, timeout=60)

    def run(lines: list[str]) -> list[str]:
        res = subprocess.run([str(d / "c_codec")], input="\n".join(lines) + "\n",
                             capture_output=True, text=True, timeout=30, check=True)
        return res.stdout.splitlines()

    return run


def _messages(n_per_type: int):
    rng = random.Random(424242)
    return [random_message(s, rng, specials=0.3) for s in all_specs() for _ in range(n_per_type)]


def test_c_decodes_python_bytes_to_the_same_values_and_reencodes_them_identically(c_codec):
    msgs = _messages(40)
    out = c_codec([f"D {spec(m).type_id} {encode(m).hex()}" for m in msgs])
    assert len(out) == len(msgs)
    for m, line in zip(msgs, out, strict=True):
        words = line.split()
        assert words[0] == "OK", (spec(m).name, line)
        assert [int(w, 16) for w in words[1:-1]] == field_bits(m), spec(m).name
        assert bytes.fromhex(words[-1]) == encode(m), spec(m).name


def test_c_encodes_values_to_the_bytes_python_encodes_and_decodes(c_codec):
    msgs = _messages(40)
    lines = [f"E {spec(m).type_id} " + " ".join(f"{b:x}" for b in field_bits(m)) for m in msgs]
    out = c_codec(lines)
    for m, line in zip(msgs, out, strict=True):
        status, hex_bytes = line.split()
        assert status == "OK"
        data = bytes.fromhex(hex_bytes)
        assert data == encode(m), spec(m).name
        assert field_bits(decode(data)) == field_bits(m)


@pytest.mark.parametrize("reason", list(BAD_PAYLOADS), ids=lambda r: r.value)
def test_c_rejects_each_malformed_payload_with_the_python_reason_code(c_codec, reason):
    data, expected = BAD_PAYLOADS[reason]
    if expected is not None:
        type_id = spec(expected).type_id
    else:
        try:
            type_id = decode_header(data).type_id
        except Exception:  # noqa: BLE001 - header unreadable: any type id will do
            type_id = 1
        type_id = type_id if type_id in {s.type_id for s in all_specs()} else 1
    (line,) = c_codec([f"D {type_id} {data.hex()}"])
    assert line == f"ERR {reason.c_code}"
    assert reason is not DecodeReason.INTERNAL
