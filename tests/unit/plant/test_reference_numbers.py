"""The plant reproduces the published sim-vfa trims, poles and matrices (issue 2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant_sim.linearize import design_model, sort_poles
from plant_sim.params import INPUT_NAMES
from plant_sim.sweep import parse_eta_range_deg, sweep
from plant_sim.trim import trim_at

REL_TOL = 1e-6


def _published(vfa_reference, eta_deg):
    for tr in vfa_reference["published_trims"]:
        if tr["eta_deg"] == eta_deg:
            return tr
    raise KeyError(eta_deg)


@pytest.mark.parametrize("eta_deg", [0, 5, 10, 15, 20])
def test_trim_inputs_match_published_to_1e6_relative(vfa_reference, eta_deg):
    pub = _published(vfa_reference, eta_deg)
    tp = trim_at(math.radians(eta_deg))
    for name, value in zip(INPUT_NAMES, tp.u, strict=True):
        expected = pub["trim_inputs"][name]
        if expected == 0.0:
            assert value == 0.0
        else:
            assert abs(value - expected) <= REL_TOL * abs(expected), name
    assert tp.residual < 1e-12
    assert tp.within_limits


@pytest.mark.parametrize("eta_deg", [0, 5, 10, 15, 20])
def test_poles_match_published_to_1e6_relative(vfa_reference, eta_deg):
    pub = _published(vfa_reference, eta_deg)
    expected = sort_poles(np.array([complex(re, im) for re, im in pub["poles_7state_A"]]))
    got = design_model(math.radians(eta_deg)).poles_full()
    assert got.shape == expected.shape
    for g, e in zip(got, expected, strict=True):
        # The altitude pole is numerically zero in both; judge it on an absolute scale of 1.
        assert abs(g - e) <= REL_TOL * max(abs(e), 1.0), (g, e)


def test_full_matrices_at_eta5_match_published_to_1e6_of_norm(vfa_reference):
    pub = vfa_reference["published_linearization_eta5"]
    a_ref, b_ref = np.array(pub["A_7x7"]), np.array(pub["B_7x5"])
    dm = design_model(math.radians(5.0))
    assert np.linalg.norm(dm.A_full - a_ref) <= REL_TOL * np.linalg.norm(a_ref)
    assert np.linalg.norm(dm.B_full - b_ref) <= REL_TOL * np.linalg.norm(b_ref)


def test_design_model_is_the_papers_selection(vfa_reference):
    pub = vfa_reference["published_linearization_eta5"]
    a_ref, b_ref = np.array(pub["A_7x7"]), np.array(pub["B_7x5"])
    keep = [0, 1, 3, 4, 5, 6]
    dm = design_model(math.radians(5.0))
    assert dm.A.shape == (6, 6) and dm.B.shape == (6, 2) and dm.C.shape == (1, 6)
    np.testing.assert_allclose(dm.A, a_ref[np.ix_(keep, keep)], atol=1e-6 * np.abs(a_ref).max())
    np.testing.assert_allclose(dm.B, b_ref[np.ix_(keep, [2, 3])], atol=1e-6 * np.abs(b_ref).max())
    np.testing.assert_array_equal(dm.C, [[1, 0, 0, 0, 0, 0]])
    # Seed paper / docs/theory/vfa-model.md: the eta = 5 deg design model is open-loop stable.
    assert np.max(dm.poles().real) < 0


def test_sweep_trims_every_eta_and_finds_first_unstable_between_11_2_and_11_4():
    result = sweep(parse_eta_range_deg("0:40:1"))
    assert len(result.points) == 41
    assert all(p.model.trim.residual < 1e-9 for p in result.points)
    first_deg = math.degrees(result.first_unstable_eta_rad)
    assert 11.2 <= first_deg <= 11.4
    # Stable below, unstable just above (the phugoid pair crosses).
    by_eta = {round(math.degrees(p.eta_rad)): p.max_real_part for p in result.points}
    assert by_eta[11] < 0 < by_eta[12]
