"""The plant's command line: outputs and one-line errors with exit code 2 (issue 2)."""

from __future__ import annotations

import json

import pytest

from plant_sim.__main__ import main


def test_trim_json_uses_the_reference_names(capsys, vfa_reference):
    assert main(["trim", "--eta-deg", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["trim_inputs"]) == set(vfa_reference["input_order"])
    assert set(out["state"]) == set(vfa_reference["state_order"])
    assert out["trim_inputs"]["thrust_lbf"] == pytest.approx(39.70911506803166, rel=1e-6)


def test_linearize_json_has_design_and_full_matrices(capsys):
    assert main(["linearize", "--eta-deg", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["design_model"]["A"]) == 6 and len(out["design_model"]["B"][0]) == 2
    assert len(out["full_model"]["A_7x7"]) == 7 and len(out["full_model"]["B_7x5"][0]) == 5
    assert len(out["design_model"]["poles"]) == 6


def test_sweep_text_and_plot(tmp_path, capsys):
    png = tmp_path / "sweep.png"
    assert main(["sweep", "--eta-deg", "10:13:1", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "first unstable eta: 11.2" in out
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("argv", [
    ["trim", "--eta-deg", "45"],
    ["trim", "--eta-deg", "nan"],
    ["trim", "--eta-deg", "abc"],
    ["linearize", "--variant", "unknown"],
    ["sweep", "--eta-deg", "0:50:1"],
    ["sweep", "--eta-deg", "5:1:1"],
    ["sweep", "--eta-deg", "0:inf:1"],
    ["fly"],
])
def test_bad_input_exits_2_with_one_line(argv, capsys):
    with pytest.raises(SystemExit) as info:
        code = main(argv)
        raise SystemExit(code)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err and "error" in err
