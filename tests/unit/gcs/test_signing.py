"""``--signing-key FILE``: the key file rules (the same as the autopilot's), clear errors that
never show the file's content, and the key handed to the link."""

from __future__ import annotations

import hashlib

import pytest

from autopilot.mavlink import signing as autopilot_signing
from gcs_tools import __main__ as entry
from gcs_tools import learn, params, setpoint, signing
from gcs_tools.protocol import mavlink

from .fakes import FakeLink, ack, connect_to, never_connect

KEY = bytes(range(1, 33))
PASSPHRASE = "correct-horse-battery-staple"


def _files(tmp_path) -> dict[str, tuple[bytes, bytes]]:
    """name -> (file content, the key it holds)."""
    return {
        "hex": (KEY.hex().encode() + b"\n", KEY),
        "HEX": (KEY.hex().upper().encode(), KEY),
        "raw": (KEY, KEY),
        "passphrase": (PASSPHRASE.encode() + b"\n", hashlib.sha256(PASSPHRASE.encode()).digest()),
        # 64 characters that are not hex: a passphrase, hashed like any other
        "64 non-hex": (b"z" * 64, hashlib.sha256(b"z" * 64).digest()),
    }


@pytest.mark.parametrize("name", ["hex", "HEX", "raw", "passphrase", "64 non-hex"])
def test_each_key_file_form_gives_the_same_key_to_the_tools_and_the_autopilot(tmp_path, name):
    content, key = _files(tmp_path)[name]
    f = tmp_path / "key"
    f.write_bytes(content)
    assert signing.load_key(f) == key
    assert autopilot_signing.load_key(f) == key


def _bad_files(tmp_path):
    (tmp_path / "empty").write_bytes(b"  \n")
    (tmp_path / "zeros").write_text("00" * 32)
    (tmp_path / "big").write_text(PASSPHRASE * 200)
    (tmp_path / "dir").mkdir()
    return {"missing": (tmp_path / "missing", "cannot read signing key"),
            "empty": (tmp_path / "empty", "is empty"),
            "zeros": (tmp_path / "zeros", "all zeros"),
            "big": (tmp_path / "big", "not a key file"),
            "dir": (tmp_path / "dir", "cannot read signing key")}


@pytest.mark.parametrize("name", ["missing", "empty", "zeros", "big", "dir"])
def test_bad_key_files_are_refused_by_both_readers_naming_the_file_not_its_content(tmp_path,
                                                                                   name):
    path, words = _bad_files(tmp_path)[name]
    for reader in (signing.load_key, autopilot_signing.load_key):
        with pytest.raises(ValueError, match=words) as exc:
            reader(path)
        assert str(path) in str(exc.value) and PASSPHRASE not in str(exc.value)


@pytest.mark.parametrize("command, argv", [(setpoint, ["22"]), (learn, []),
                                           (params, ["get", "AS_MAX"])])
def test_a_bad_key_file_exits_2_with_one_line_before_connecting(tmp_path, capsys, command,
                                                                argv):
    (tmp_path / "zeros").write_text("00" * 32)
    assert command.main([*argv, "--signing-key", str(tmp_path / "zeros")],
                        connect=never_connect) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error: signing key in" in err and "all zeros" in err


def test_the_key_goes_to_the_link_and_is_not_printed(tmp_path, capsys):
    f = tmp_path / "key"
    f.write_text(KEY.hex())
    link = FakeLink(lambda m, lk: [(0.01, ack(m.command, mavlink.MAV_RESULT_ACCEPTED))])
    connect = connect_to(link)
    assert setpoint.main(["22", "--signing-key", str(f)], connect=connect) == 0
    assert connect.keys == [KEY]
    out = capsys.readouterr()
    assert KEY.hex() not in out.out + out.err and "ACCEPTED" in out.out
    connect_unsigned = connect_to(FakeLink(lambda m, lk: [(0.01, ack(m.command, 0))]))
    assert setpoint.main(["22"], connect=connect_unsigned) == 0
    assert connect_unsigned.keys == [None]


def test_signing_key_before_the_command_is_passed_to_it(tmp_path, capsys):
    assert entry._global_options(["--signing-key", "k", "learn", "--timeout", "5"]) == (
        ["learn", "--timeout", "5"], ["--signing-key", "k"])
    assert entry._global_options(["--signing-key=k", "setpoint", "20"]) == (
        ["setpoint", "20"], ["--signing-key=k"])
    assert entry.main(["--signing-key"]) == 2
    # a bad key named before the command is refused by the command, before connecting
    assert entry.main(["--signing-key", str(tmp_path / "missing"), "setpoint", "20"]) == 2
    err = capsys.readouterr().err
    assert "hfa-gcs setpoint: error: cannot read signing key" in err
