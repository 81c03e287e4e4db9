"""studies/oe_ladder.py: one flight of two mirrored windows, fitted by output error."""

from __future__ import annotations

import pytest

from hfa_bus import PlantModel
from hfa_harness.campaigns import Judge
from studies import oe_ladder


def test_on_the_linear_plant_without_noise_the_fit_is_the_plant():
    # the odd part of a linear plant's windows is its response, exactly: the fit from a
    # model 5 % off must land on plant_sim's linearization (what the judge measures with)
    r = oe_ladder.one_seed(0.0, 0, 1e-3, 20.0, 5.0, 0.05, Judge(),
                           plant_model=PlantModel.LINEAR)
    assert not r["reason"], r["reason"]
    assert r["gap"] <= 1e-7
    assert 0 < r["deta"] < 0.5 and 0 < r["dv"] < 0.5


@pytest.mark.parametrize("argv", [["--scales", "-1"], ["--seeds", "0"], ["--rms", "0.5"],
                                  ["--window", "2"], ["--gap", "-1"],
                                  ["--start-error", "0.9"]])
def test_the_cli_refuses_bad_input_with_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        oe_ladder.main(argv)
    assert exc.value.code == 2 and "error" in capsys.readouterr().err
