"""``make report`` runs end to end (with fewer repeated episodes) and writes every figure and
the numbers it promises; the figures themselves are checked by eye (issue 7)."""

from __future__ import annotations

import re

import pytest

from report.build import run

pytestmark = [pytest.mark.integration, pytest.mark.long, pytest.mark.timeout(900)]


def test_report_writes_its_figures_and_computed_numbers(tmp_path):
    readme = run(tmp_path, n_repeats=2, envelope_deg=(5, 6), noise_seeds=range(1),
                 noise_scales=(0.0, 1.0), limits_seeds=range(1), limits_rms=(1e-3,),
                 oe_seeds=range(1), oe_scales=(0.001,), oe_window_s=40.0)
    text = readme.read_text()
    for png in re.findall(r"\]\((fig[\w]+\.png)\)", text):
        data = (tmp_path / png).read_bytes()
        assert data[:4] == b"\x89PNG" and len(data) > 20_000, png
    assert len(re.findall(r"\]\((fig[\w]+\.png)\)", text)) == 10  # Figs. 3-4, 7-18, envelope
    assert "first unstable dihedral is 11.2" in text
    assert "K0 = 0 is not admissible" in text
    assert "Algorithm 2 on the nonlinear plant" in text and "is refused" in text
    assert "The envelope learned in flight" in text and "| 6 |" in text
    assert "Learning on noisy sensors" in text and "| typical x 1 |" in text
    assert "Output error on antithetic windows" in text and "| typical x 0.001 | 1/1 |" in text
    assert "fitted model, IV" in text and "| typical x 0.01 | 0.001 | 0 | gap" in text
    single_gap = r"cost gap (?:on the linearization )?([0-9.]+e[+-]?[0-9]+)"
    gaps = [float(g) for g in re.findall(single_gap, text)]
    assert gaps and max(gaps) < 1e-3  # every learned gain in the report meets the bar
