import math

import pytest

from autopilot.parameters import (
    PARAMETERS,
    TRIM_AIRSPEED_M_S,
    ParameterStore,
    ParamType,
    gain_name,
    markdown_table,
)
from autopilot.state_store import StateStore


def test_every_definition_fits_mavlink_and_is_typed():
    names = [d.name for d in PARAMETERS]
    assert len(names) == len(set(names))
    for d in PARAMETERS:
        assert 1 <= len(d.name) <= 16 and d.name.isascii()
        assert d.type in (ParamType.INT32, ParamType.REAL32)
        assert d.minimum <= d.default <= d.maximum
        assert d.description


def test_learned_gain_is_2x8_and_read_only():
    for i in range(2):
        for j in range(8):
            d = ParameterStore().definition(gain_name(i, j))
            assert d.read_only
    assert gain_name(1, 7) == "IRL_K1_7"
    with pytest.raises(KeyError):
        ParameterStore().definition(gain_name(1, 8))


def test_cruise_default_is_the_68_ft_s_trim():
    assert ParameterStore().get("AS_CRUISE") == pytest.approx(20.7264, abs=1e-9)
    assert TRIM_AIRSPEED_M_S == pytest.approx(68 * 0.3048, abs=1e-12)


@pytest.mark.parametrize("name,value,why", [
    ("AS_MAX", 99.0, "outside"),
    ("AS_MAX", float("nan"), "not finite"),
    ("AS_MAX", float("inf"), "not finite"),
    ("IRL_K0_3", 1.0, "read-only"),
    ("IRL_ALGO", 1.5, "not an integer"),
    ("AS_MIN", 25.0, "must not exceed"),  # above the cruise airspeed
    ("NO_SUCH", 1.0, "unknown"),
])
def test_bad_sets_are_refused_and_change_nothing(name, value, why):
    p = ParameterStore()
    before = p.values()
    r = p.set(name, value)
    assert not r.ok and why in r.reason
    assert p.values() == before


def test_int32_values_are_stored_as_int():
    p = ParameterStore()
    assert p.set("EXC_NSINES", 80.0).ok
    assert p.get("EXC_NSINES") == 80 and isinstance(p.get("EXC_NSINES"), int)


def test_internal_set_may_write_read_only_and_notifies_listeners():
    p = ParameterStore()
    seen = []
    p.add_listener(lambda n, v: seen.append((n, v)))
    assert p.set_many_internal({gain_name(0, 0): 0.5, "IRL_K_VALID": 1}).ok
    assert sorted(seen) == [("IRL_K0_0", 0.5), ("IRL_K_VALID", 1)]
    assert not p.set_many_internal({gain_name(0, 1): 0.5, "IRL_K_VALID": 7}).ok
    assert p.get(gain_name(0, 1)) == 0.0  # all or nothing


def test_unchanged_set_does_not_notify():
    p = ParameterStore()
    seen = []
    p.add_listener(lambda n, v: seen.append(n))
    r = p.set("AS_MAX", 22.5)  # the default
    assert r.ok and not r.changed and seen == []


def test_values_persist_and_reload(tmp_path):
    p = ParameterStore(StateStore(tmp_path))
    assert p.set("AS_MAX", 28.5).ok
    q = ParameterStore(StateStore(tmp_path))
    assert q.get("AS_MAX") == 28.5 and q.load_error == ""


def test_read_only_outputs_are_not_written_on_their_own_but_with_the_next_change(tmp_path):
    # The learned-gain mirror is rebuilt from the learned gain at start-up: no disk I/O
    # (an fsync) on the learning's hand-off for it.
    p = ParameterStore(StateStore(tmp_path))
    assert p.set("AS_MAX", 22.0).ok
    before = (tmp_path / "parameters.json").read_bytes()
    assert p.set_internal(gain_name(1, 7), -0.25).ok and p.get(gain_name(1, 7)) == -0.25
    assert (tmp_path / "parameters.json").read_bytes() == before
    assert p.set("AS_MAX", 22.25).ok
    q = ParameterStore(StateStore(tmp_path))
    assert q.get("AS_MAX") == 22.25 and q.get(gain_name(1, 7)) == -0.25


def test_corrupt_file_keeps_defaults_reports_and_keeps_the_file(tmp_path):
    store = StateStore(tmp_path)
    store.path("parameters").write_text("{not json", encoding="utf-8")
    p = ParameterStore(store)
    assert "corrupt" in p.load_error
    assert p.get("AS_MAX") == 22.5
    assert list(tmp_path.glob("parameters.corrupt-*.json"))


def test_out_of_bounds_stored_value_is_ignored_with_report(tmp_path):
    store = StateStore(tmp_path)
    store.save("parameters", {"version": 1, "values": {"AS_MAX": 1e9, "AS_MIN": 16.0}})
    p = ParameterStore(store)
    assert p.get("AS_MAX") == 22.5 and p.get("AS_MIN") == 16.0
    assert "AS_MAX" in p.load_error


def test_failed_write_keeps_the_old_value(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    p = ParameterStore(StateStore(blocker / "sub"))  # cannot create a directory under a file
    r = p.set("AS_MAX", 28.0)
    assert not r.ok and "not stored" in r.reason
    assert p.get("AS_MAX") == 22.5


def test_docs_table_lists_every_parameter():
    table = markdown_table()
    assert all(f"| {d.name} |" in table for d in PARAMETERS)
    assert not any(math.isnan(d.default) for d in PARAMETERS)
