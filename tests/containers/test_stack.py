"""The container harness (scripts/containers/stack.py) fails when it should, and says why.

``make test-containers`` runs the harness itself on the real stack just before these
tests; here it runs against deliberately broken overrides, a broken podman
configuration and bad arguments, and must exit non-zero with the reason and the logs
of the failing service. Each run is bounded by its own timeouts and a subprocess one;
the runs that start containers publish the stack's ports, so they run one at a time.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
STACK = REPO / "scripts" / "containers" / "stack.py"
PROJECT = "hfa-sitl-citest"  # not the harness's default: never touches a real run's containers
RUN_TIMEOUT_S = 600.0

pytestmark = pytest.mark.integration


def run_stack(*args: str) -> subprocess.CompletedProcess:
    result = subprocess.run([sys.executable, str(STACK), "--project", PROJECT, *args],
                            cwd=REPO, capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    result.output = result.stdout + result.stderr
    return result


def no_containers_left() -> list[str]:
    out = subprocess.run(["podman", "ps", "-a", "--filter",
                          f"label=com.docker.compose.project={PROJECT}", "--format",
                          "{{.Names}}"], env=podman_env(), capture_output=True, text=True,
                         timeout=60, check=True)
    return out.stdout.split()


def podman_env() -> dict[str, str]:
    import os

    return {**os.environ, "CONTAINERS_CONF": str(REPO / "docker/offline/containers.conf")}


def write(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_a_broken_compose_file_fails_before_any_container_starts(tmp_path):
    broken = write(tmp_path, "broken.yml", "services:\n  plant:\n    ports: 5760\n")
    result = run_stack("--override", broken)
    assert result.returncode == 1, result.output
    assert "container test FAILED: docker-compose rejected the compose files" in result.output
    assert "services.plant.ports contains an invalid type" in result.output
    assert "podman API service" not in result.output  # rejected before the engine is used
    assert "Traceback" not in result.output


def test_a_service_failing_its_healthcheck_fails_the_run_and_prints_its_logs(images, tmp_path):
    # The plant's probe aimed at a closed port: it runs and logs, but is never healthy.
    override = write(tmp_path, "plant-unhealthy.yml", """\
services:
  plant:
    healthcheck:
      test: ["CMD", "python", "docker/healthcheck.py", "tcp", "127.0.0.1:1"]
      interval: 2s
      timeout: 5s
      retries: 3
      start_period: 0s
""")
    result = run_stack("--override", override)
    assert result.returncode == 1, result.output
    assert "container test FAILED: plant failed its healthcheck" in result.output
    assert "----- logs of plant (running, unhealthy) -----" in result.output
    assert "healthcheck: exit 1: tcp 127.0.0.1:1: unhealthy" in result.output
    # its log as compose shows it (what the plant printed depends on how fast numba compiled)
    assert f"Attaching to {PROJECT}_plant_1" in result.output
    assert "down after the failure: nothing left" in result.output
    assert "podman API service PID" in result.output and "stopped" in result.output
    assert "Traceback" not in result.output
    assert no_containers_left() == []


def test_an_unhealthy_dependency_fails_compose_up_and_prints_its_logs(images, tmp_path):
    # compose itself refuses to start the plant on an unhealthy router. Probes fail only
    # after the 10 s start period (podman's rule, as Docker's), so the router has printed
    # its first line by then (it takes 1-3 s).
    override = write(tmp_path, "router-unhealthy.yml", """\
services:
  zenoh-router:
    healthcheck:
      test: ["CMD", "python", "docker/healthcheck.py", "tcp", "127.0.0.1:1"]
      interval: 2s
      timeout: 5s
      retries: 1
      start_period: 10s
""")
    result = run_stack("--override", override)
    assert result.returncode == 1, result.output
    assert "container test FAILED: docker-compose up failed" in result.output
    assert "is unhealthy" in result.output  # compose's own error
    assert "----- logs of zenoh-router (running, unhealthy) -----" in result.output
    assert "hfa_bus router listening on tcp/0.0.0.0:7447" in result.output, result.output
    assert "----- logs of plant" not in result.output  # only the failing service's
    assert "Traceback" not in result.output
    assert no_containers_left() == []


def test_an_engine_that_cannot_start_fails_and_says_why(tmp_path):
    conf = write(tmp_path, "containers.conf", '[engine]\nruntime = "runc"\n[containers\n')
    result = run_stack("--containers-conf", conf)
    assert result.returncode == 1, result.output
    assert "container test FAILED: podman cannot start" in result.output
    assert "decode configuration" in result.output  # podman's own reason
    assert "Traceback" not in result.output


def test_bad_arguments_exit_2_with_a_clear_error(tmp_path):
    result = run_stack("--override", str(tmp_path / "missing.yml"))
    assert result.returncode == 2
    assert "missing.yml: no such file" in result.stderr
    assert "Traceback" not in result.output
