"""Fixtures of the container tests: the images they need, built by the project's script."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PREPARE = REPO / "scripts" / "containers" / "prepare.sh"


@pytest.fixture(scope="session")
def images() -> None:
    """podman, the base image and hfa-sitl:latest, as ``make test-containers`` has them.

    ``make test-containers`` prepares them just before (HFA_CONTAINERS_PREPARED=1);
    otherwise the script runs here (idempotent: a present base image is reused, the
    project image is rebuilt from podman's layer cache). A failure is an error, not a skip.
    """
    if os.environ.get("HFA_CONTAINERS_PREPARED") == "1":
        return
    result = subprocess.run(["bash", str(PREPARE)], cwd=REPO, env={**os.environ,
                            "PY": sys.executable}, capture_output=True, text=True,
                            timeout=1800)
    assert result.returncode == 0, f"{PREPARE.name} failed:\n{result.stdout}{result.stderr}"
