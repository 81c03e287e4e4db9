"""The HIL and check command lines refuse bad input with one line and exit 2 (no bus opened)."""

from __future__ import annotations

import pytest

from hfa_bus.__main__ import main as bus_main
from hfa_bus.hil.__main__ import main as hil_main


@pytest.mark.parametrize("argv, message", [
    (["record", "--seconds", "0", "--out", "x.hfar"], "--seconds must be in (0, 86400]"),
    (["record", "--seconds", "1", "--out", "x", "--vehicle", "Bad!"], "invalid vehicle name"),
    (["replay", "--in", "/nonexistent/session.hfar"], "No such file"),
    (["device", "--sensor-hz", "-5"], "--sensor-hz must be in (0, 10000]"),
    (["device", "--connect", "nonsense"], "bad zenoh endpoint"),
])
def test_hil_cli_bad_arguments_exit_2_with_one_line(argv, message, capsys):
    assert hil_main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err


def test_replay_of_a_file_that_is_not_a_recording_exits_2(tmp_path, capsys):
    f = tmp_path / "junk.hfar"
    f.write_bytes(b"not a recording at all")
    assert hil_main(["replay", "--in", str(f)]) == 2
    assert "not a recording: magic" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["check", "--seconds", "0"], "--seconds must be in (0, 3600]"),
    (["check", "--vehicle", "UPPER"], "invalid vehicle name"),
    (["check", "--rate-tolerance", "2"], "rate tolerance must be in (0, 1)"),
    (["check", "--min-samples", "1"], "min samples must be >= 2"),
    (["check", "--mode", "satellite"], "zenoh mode must be one of"),
])
def test_check_cli_bad_arguments_exit_2_with_one_line(argv, message, capsys):
    assert bus_main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
