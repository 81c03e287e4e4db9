"""The site's generated parameter page is current and complete (docs/hooks/reference_pages.py)."""

from __future__ import annotations

import importlib.util
import pathlib

from autopilot.parameters import PARAMETERS

REPO = pathlib.Path(__file__).resolve().parents[2]


def _generator():
    spec = importlib.util.spec_from_file_location(
        "reference_pages", REPO / "docs" / "hooks" / "reference_pages.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_committed_parameter_page_equals_the_generated_one():
    gen = _generator()
    committed = (REPO / gen.PARAMETERS_PAGE).read_text()
    assert committed == gen.parameters_markdown(), (
        f"{gen.PARAMETERS_PAGE} is stale: run `{gen.WRITE_COMMAND}`")


def test_every_parameter_is_listed_once_under_its_prefix_read_only_marked():
    gen = _generator()
    text = gen.parameters_markdown()
    for d in PARAMETERS:
        rows = [line for line in text.splitlines() if line.startswith(f"| `{d.name}`")]
        assert len(rows) == 1, d.name
        assert ("(read-only)" in rows[0]) == d.read_only, d.name
        prefix = d.name.split("_", 1)[0]
        section = text[:text.index(rows[0])].rsplit("\n## ", 1)[1]
        assert section.startswith(f"`{prefix}_`"), d.name


def test_a_new_prefix_gets_a_section_of_its_own():
    from autopilot.parameters import ParamDef, ParamType

    gen = _generator()
    extra = ParamDef("WX_GUST", ParamType.REAL32, 0.0, 0.0, 10.0, "m/s", "Gust | size")
    text = gen.parameters_markdown((*PARAMETERS, extra))
    assert "## `WX_`: Other" in text and "Gust \\| size" in text


def test_the_build_hook_names_a_stale_page(monkeypatch, tmp_path):
    gen = _generator()
    assert gen._stale_pages() == []
    monkeypatch.setattr(gen, "REPO", tmp_path)
    stale = gen._stale_pages()
    assert len(stale) == 2 and gen.WRITE_COMMAND in stale[0]
