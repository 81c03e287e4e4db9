import pytest

from gcs_tools import params
from gcs_tools.protocol import decode_param, encode_param, float32, mavlink

from .fakes import FakeLink, connect_to, never_connect, param_value, statustext

INT32 = mavlink.MAV_PARAM_TYPE_INT32
REAL32 = mavlink.MAV_PARAM_TYPE_REAL32


def test_c_cast_integers_travel_as_their_float_value():
    assert encode_param(6, INT32, c_cast=True) == 6.0
    assert decode_param(6.0, INT32, c_cast=True) == 6


def test_bytewise_integers_round_trip_through_the_float_bits():
    wire = encode_param(6, INT32, c_cast=False)
    assert wire != 6.0 and decode_param(wire, INT32, c_cast=False) == 6
    wire = encode_param(-3, mavlink.MAV_PARAM_TYPE_INT8, c_cast=False)
    assert decode_param(wire, mavlink.MAV_PARAM_TYPE_INT8, c_cast=False) == -3


def test_reals_are_unchanged_by_either_encoding():
    assert decode_param(encode_param(0.25, REAL32, False), REAL32, False) == 0.25


def test_echo_comparison_is_at_float32_precision():
    assert params.echo_matches(0.1, float32(0.1), REAL32)
    assert not params.echo_matches(0.1, 0.2, REAL32)
    assert params.echo_matches(6.4, 6, INT32)


def test_names_longer_than_16_or_non_ascii_are_rejected():
    assert params.check_name("IRL_K0_0") == "IRL_K0_0"
    for bad in ("", "X" * 17, "ÄS_MAX", "A\tB"):
        with pytest.raises(ValueError):
            params.check_name(bad)


def test_values_are_formatted_by_type():
    assert params.format_value(6, INT32) == "6"
    assert params.format_value(float32(0.1), REAL32) == "0.1"
    line = params.format_param(params.Param("AS_MAX", 30.0, REAL32, 1, 48))
    assert line.split() == ["AS_MAX", "30", "REAL32"]


@pytest.mark.parametrize("argv", [["set", "AS_MAX", "nan"], ["set", "AS_MAX", "x"],
                                  ["get", "X" * 17], ["bogus"], [], ["set", "AS_MAX"]])
def test_bad_params_input_exits_2_before_connecting(argv, capsys):
    assert params.main(argv, connect=never_connect) == 2
    err = capsys.readouterr().err
    assert err.startswith("hfa-gcs params: error:") and err.count("\n") == 1


class ParamVehicle:
    """Five parameters; drops the first answer for index 3 to exercise the re-request."""

    def __init__(self):
        self.values = {"A": 1.0, "B": 2.0, "C": 3.0, "D": 4.0, "E": 5.0}
        self.names = list(self.values)
        self.dropped = False
        self.max_e = 10.0

    def pv(self, name):
        return param_value(name, self.values[name], self.names.index(name), len(self.names))

    def __call__(self, msg, link):
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            out = []
            for i, n in enumerate(self.names):
                if i == 3 and not self.dropped:
                    self.dropped = True
                    continue
                out.append((0.01 * (i + 1), self.pv(n)))
            return out
        if kind == "PARAM_REQUEST_READ":
            name = self.names[msg.param_index] if msg.param_index >= 0 else msg.param_id
            return [(0.01, self.pv(name))] if name in self.values else []
        if kind == "PARAM_SET":
            if msg.param_value <= self.max_e:
                self.values[msg.param_id] = msg.param_value
                return [(0.01, self.pv(msg.param_id))]
            return [(0.01, self.pv(msg.param_id)), (0.02, statustext("E: out of range"))]
        return []


def test_list_recovers_a_lost_value_by_index():
    link = FakeLink(ParamVehicle())
    got, count = params.fetch_all(link, timeout_s=5.0)
    assert count == 5 and sorted(p.name for p in got) == ["A", "B", "C", "D", "E"]
    assert [m.param_index for m in link.sent_of("PARAM_REQUEST_READ")] == [3]


def test_list_prints_every_parameter_and_the_count(capsys):
    assert params.main(["list"], connect=connect_to(FakeLink(ParamVehicle()))) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out[:5]] == ["A", "B", "C", "D", "E"]
    assert out[-1] == "5 of 5 parameters"


def test_set_reports_the_echoed_value(capsys):
    assert params.main(["set", "E", "7.5"], connect=connect_to(FakeLink(ParamVehicle()))) == 0
    assert capsys.readouterr().out.strip() == "E = 7.5 (echoed)"


def test_rejected_set_exits_1_with_kept_value_and_reason(capsys):
    assert params.main(["set", "E", "99"], connect=connect_to(FakeLink(ParamVehicle()))) == 1
    assert "E: set to 99 rejected, vehicle keeps 5: E: out of range" in capsys.readouterr().err


def test_get_of_an_unknown_name_exits_1(capsys):
    assert params.main(["get", "NOPE", "--timeout", "1"],
                       connect=connect_to(FakeLink(ParamVehicle()))) == 1
    assert "NOPE: no such parameter" in capsys.readouterr().err
