"""docker-compose.yml is valid for a real compose implementation and wired as documented."""

from __future__ import annotations

import json
from importlib.metadata import version

import pytest
import zenoh

from tests.integration.compose.compose_local import (
    REPO,
    resolved_config,
    run_compose,
    volume_mounts,
)

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def config() -> dict:
    return resolved_config("test")


def test_compose_file_validates_with_docker_compose_config():
    result = run_compose("config", "--quiet")
    assert result.returncode == 0, result.stderr


def test_a_broken_compose_file_is_rejected_so_the_validation_is_real(tmp_path):
    bad = tmp_path / "docker-compose.yml"
    bad.write_text("services:\n  plant:\n    image: hfa-sitl:latest\n    ports: 5760\n")
    result = run_compose("config", "--quiet", compose_file=bad)
    assert result.returncode != 0
    assert "ports" in result.stderr


def test_router_image_tag_is_the_pinned_eclipse_zenoh_version_with_its_config_mounted(config):
    router = config["services"]["zenoh-router"]
    assert router["image"] == f"eclipse/zenoh:{version('eclipse-zenoh')}" == "eclipse/zenoh:1.10.2"
    assert router["command"] == ["--config", "/zenoh/config.json5"]
    mounts = [(src, ro) for src, dst, ro in volume_mounts(router) if dst == "/zenoh/config.json5"]
    assert len(mounts) == 1 and mounts[0][1], "config must be mounted read-only"
    assert (REPO / "docker" / "zenoh-router.json5").samefile(mounts[0][0])


def test_router_config_parses_with_zenoh_and_listens_where_the_services_connect(config):
    conf = zenoh.Config.from_file(str(REPO / "docker" / "zenoh-router.json5"))
    assert json.loads(conf.get_json("mode")) == "router"
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    assert json.loads(conf.get_json("transport/link/tx/lease")) == 1000
    rest_port = json.loads(conf.get_json("plugins/rest/http_port"))
    probe = " ".join(config["services"]["zenoh-router"]["healthcheck"]["test"])
    assert f"http://127.0.0.1:{rest_port}/@/*/router" in probe  # the healthcheck's REST probe
    listen = json.loads(conf.get_json("listen/endpoints"))
    ports = {ep.rsplit(":", 1)[1] for ep in listen}
    for name in ("plant", "autopilot"):
        env = config["services"][name]["environment"]
        assert env["HFA_ZENOH_MODE"] == "client"
        host, port = env["HFA_ZENOH_CONNECT"].split("/", 1)[1].split(":")
        assert host == "zenoh-router" and port in ports


def test_published_ports_are_on_loopback_only(config):
    for name, svc in config["services"].items():
        for p in svc.get("ports", []):
            assert p.startswith("127.0.0.1:"), f"{name} publishes {p} beyond loopback"
    assert "127.0.0.1:5760:5760/tcp" in config["services"]["autopilot"]["ports"]


def test_services_are_configured_by_environment_with_defaults(config):
    plant = config["services"]["plant"]["environment"]
    assert plant["HFA_SYNC"] == "realtime" and plant["HFA_VEHICLE"] == "vfa1"
    assert plant["HFA_SENSOR_HZ"] == "100" and plant["HFA_MEASUREMENT"] == "full"
    assert config["services"]["autopilot"]["environment"]["HFA_MAVLINK_BIND"] == "0.0.0.0"


def test_long_running_services_have_healthchecks_and_wait_for_healthy_dependencies(config):
    s = config["services"]
    for name in ("zenoh-router", "plant", "autopilot"):
        assert s[name]["healthcheck"]["test"], name
    assert s["plant"]["depends_on"]["zenoh-router"]["condition"] == "service_healthy"
    assert s["gcs-check"]["depends_on"]["autopilot"]["condition"] == "service_healthy"
    assert s["gcs-check"]["profiles"] == ["test"]


def test_project_image_runs_the_repository_as_its_workdir():
    text = (REPO / "Dockerfile").read_text()
    assert "WORKDIR /app" in text and "COPY docker ./docker" in text
    # users build on python:3.11-slim; CI passes its offline base (scripts/containers)
    assert "ARG BASE_IMAGE=python:3.11-slim" in text
    assert text.count("FROM ${BASE_IMAGE}") == 2  # the build stage and the image


OFFLINE_OVERRIDE = REPO / "docker" / "offline" / "compose.yml"


def test_offline_override_changes_only_the_router_and_the_ulimits(config):
    # make test-containers runs docker-compose.yml with this override: anything else it
    # changed would be tested in place of what Docker users run.
    offline = resolved_config("test", overrides=(OFFLINE_OVERRIDE,))
    assert set(offline["services"]) == set(config["services"])
    limits = {"nofile": {"soft": 1024, "hard": 4096}, "nproc": {"soft": 4096, "hard": 8192}}
    for name, svc in offline["services"].items():
        assert svc.pop("ulimits") == limits, name
        if name == "zenoh-router":
            assert svc.pop("image") == "hfa-sitl:latest"
            assert svc.pop("command") == ["python", "-m", "hfa_bus", "router",
                                          "--listen", "tcp/0.0.0.0:7447"]
            assert svc.pop("healthcheck")["test"] == ["CMD", "python", "docker/healthcheck.py",
                                                      "tcp", "127.0.0.1:7447"]
            base = dict(config["services"][name])
            for key in ("image", "command", "healthcheck"):
                base.pop(key)
            assert svc == base
        else:
            assert svc == config["services"][name], name
    assert offline.get("networks") == config.get("networks")
    assert offline["volumes"] == config["volumes"]


def test_router_stand_in_listens_where_the_zenohd_config_does(config):
    conf = zenoh.Config.from_file(str(REPO / "docker" / "zenoh-router.json5"))
    offline = resolved_config(overrides=(OFFLINE_OVERRIDE,))
    command = offline["services"]["zenoh-router"]["command"]
    assert json.loads(conf.get_json("listen/endpoints")) == [command[command.index("--listen") + 1]]
