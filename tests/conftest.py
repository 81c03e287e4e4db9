"""Shared test fixtures: the project's copy of the published VFA reference numbers."""

from __future__ import annotations

import json
import pathlib

import pytest

DATA_DIR = pathlib.Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def vfa_reference() -> dict:
    """tests/data/vfa-reference.json (a copy; tests never read ../shared)."""
    return json.loads((DATA_DIR / "vfa-reference.json").read_text())
