"""Generated artefacts match the definition; the command line is thin and fails cleanly."""

from __future__ import annotations

from pathlib import Path

from hfa_bus.__main__ import main
from hfa_bus.c_header import c_header
from hfa_bus.doc import DOC_PATH, contract_markdown
from hfa_bus.messages import all_specs

REPO = Path(__file__).resolve().parents[3]


def test_committed_contract_document_equals_the_generated_one():
    committed = (REPO / DOC_PATH).read_text()
    assert committed == contract_markdown(), (
        "docs/bus-contract.md is stale: run `python -m hfa_bus doc --write`")


def test_document_lists_every_field_with_its_offset_and_unit():
    text = contract_markdown()
    for s in all_specs():
        assert f"### {s.name} (type {s.type_id}, {s.size} bytes)" in text
        for f in s.body:
            assert f"| {f.offset} | {f.wire} | `{f.name}` | {f.unit} |" in text


def test_document_states_the_timing_rules_with_the_contract_constants():
    text = contract_markdown()
    assert "0.2 s (wall time)" in text            # actuator watchdog
    assert "default 0.5 s" in text                # lockstep timeout
    assert "1000 ms" in text                      # lease
    assert "`hfa/<vehicle>/@v1/alive/plant`" in text


def test_c_header_defines_every_message_and_error_code():
    text = c_header()
    for s in all_specs():
        assert f"_TYPE {s.type_id}u" in text and f"_SIZE {s.size}u" in text
    for name in ("hfa_sensors_encode", "hfa_actuator_command_decode", "HFA_ERR_BAD_MAGIC (-2)",
                 "#define HFA_MAGIC \"HFA1\"", "HFA_SENSOR_VALID_AIRSPEED 0x1u"):
        assert name in text


def test_cli_writes_doc_and_header_to_given_paths(tmp_path, capsys):
    assert main(["doc", "--output", str(tmp_path / "d.md")]) == 0
    assert (tmp_path / "d.md").read_text() == contract_markdown()
    assert main(["c-header", "--output", str(tmp_path / "inc" / "hfa_bus.h")]) == 0
    assert (tmp_path / "inc" / "hfa_bus.h").read_text() == c_header()
    assert main(["doc"]) == 0
    assert capsys.readouterr().out == contract_markdown()


def test_cli_bad_arguments_exit_2_with_one_line(capsys):
    assert main(["frobnicate"]) == 2
    assert main(["router", "--listen", "not-an-endpoint"]) == 2
    err = capsys.readouterr().err
    assert "bad zenoh endpoint 'not-an-endpoint'" in err
