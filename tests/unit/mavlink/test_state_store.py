import json

import pytest

from autopilot.state_store import StateStore, StateStoreError


def test_saved_record_loads_back_identical(tmp_path):
    s = StateStore(tmp_path / "state")
    s.save("gain", {"K": [[1.0, 2.0], [3.0, 4.5]], "n": 3})
    assert s.load("gain").data == {"K": [[1.0, 2.0], [3.0, 4.5]], "n": 3}
    assert not list((tmp_path / "state").glob("*.tmp"))  # no temp file left behind


def test_missing_record_is_none_without_error(tmp_path):
    r = StateStore(tmp_path).load("nothing")
    assert r.data is None and r.error == ""


def test_corrupt_record_is_moved_aside_and_reported(tmp_path):
    s = StateStore(tmp_path)
    s.path("p").write_text('{"values": {"A": 1', encoding="utf-8")
    r = s.load("p")
    assert r.data is None and "corrupt" in r.error
    assert r.moved_to is not None and r.moved_to.read_text() == '{"values": {"A": 1'
    assert not s.path("p").exists()


def test_non_finite_value_is_refused_and_old_record_kept(tmp_path):
    s = StateStore(tmp_path)
    s.save("p", {"x": 1.0})
    with pytest.raises(StateStoreError):
        s.save("p", {"x": float("nan")})
    assert json.loads(s.path("p").read_text()) == {"x": 1.0}


def test_record_names_cannot_escape_the_directory(tmp_path):
    with pytest.raises(ValueError):
        StateStore(tmp_path).path("../etc")
