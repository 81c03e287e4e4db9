"""docker-compose.yml run as local processes: router, plant, autopilot, and the GCS check.

Each service's own ``command`` and ``environment`` (as resolved by docker-compose)
run as a process on loopback; ``depends_on`` conditions are honoured by running
each service's own healthcheck command locally. The zenoh router port and the
autopilot's MAVLink instance are moved to free ports, so the test can run beside
other SITL stacks. Everything is bounded in time; processes are killed by PID.
"""

from __future__ import annotations

import socket
import subprocess
import time

import pytest

from tests.integration.bus.conftest import free_port
from tests.integration.compose.compose_local import (
    REPO,
    LocalService,
    base_env,
    local_services,
    resolved_config,
)

pytestmark = pytest.mark.integration

MAVLINK_TCP = 5760
ROUTER_PORT = 7447
HEALTH_DEADLINE_S = 150.0  # the plant's start_period is 60 s (numba compiles on first start)
GCS_DEADLINE_S = 150.0


def _free(kind: int, port: int) -> bool:
    with socket.socket(socket.AF_INET, kind) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def free_mavlink_instance() -> int:
    """An autopilot instance N whose ports (TCP 5760+10N, UDP 18570+N, 14580+N) are free.

    Instances from 20 keep clear of the ports a developer's own SITL (N = 0..3) uses.
    """
    for n in range(20, 60):
        if (_free(socket.SOCK_STREAM, MAVLINK_TCP + 10 * n)
                and _free(socket.SOCK_DGRAM, 18570 + n) and _free(socket.SOCK_DGRAM, 14580 + n)):
            return n
    raise AssertionError("no free MAVLink instance in 20..59")


def wait_healthy(svc: LocalService, proc: subprocess.Popen, env: dict, log) -> None:
    assert svc.healthcheck, f"{svc.name} has no healthcheck runnable without Docker"
    deadline = time.monotonic() + HEALTH_DEADLINE_S
    last = ""
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"{svc.name} exited with {proc.returncode}: {log()}"
        try:
            r = subprocess.run(svc.healthcheck, cwd=REPO, env=env, capture_output=True,
                               text=True, timeout=30)
        except subprocess.TimeoutExpired:
            continue
        if r.returncode == 0:
            return
        last = (r.stdout + r.stderr)[-800:]
        time.sleep(1.0)
    raise AssertionError(f"{svc.name} not healthy in {HEALTH_DEADLINE_S} s: {last}\n{log()}")


def test_compose_services_as_processes_fly_and_the_gcs_check_passes(tmp_path):
    instance = free_mavlink_instance()
    router_port = free_port()
    port_map = {ROUTER_PORT: router_port, MAVLINK_TCP: MAVLINK_TCP + 10 * instance}
    services = local_services(resolved_config("test"), port_map, tmp_path,
                              extra_env={"autopilot": {"HFA_INSTANCE": str(instance)}})
    names = [s.name for s in services]
    assert names.index("zenoh-router") < names.index("plant") < names.index("autopilot") < (
        names.index("gcs-check"))
    running: dict[str, tuple[subprocess.Popen, LocalService, dict]] = {}
    logs = {}
    files = []

    def log_of(name: str) -> str:
        return logs[name].read_text()[-2000:] if name in logs else ""

    def all_logs() -> str:
        return "\n".join(f"--- {n}:\n{log_of(n)}" for n in running)

    gcs = None
    try:
        for svc in services:
            for dep, condition in svc.depends_on.items():
                proc, dep_svc, dep_env = running[dep]
                if condition == "service_healthy":
                    wait_healthy(dep_svc, proc, dep_env, lambda d=dep: log_of(d))
            env = {**base_env(), **svc.env}
            if "test" in svc.profiles:
                gcs = subprocess.run(svc.argv, cwd=REPO, env=env, capture_output=True,
                                     text=True, timeout=GCS_DEADLINE_S)
                continue
            logs[svc.name] = tmp_path / f"{svc.name}.log"
            out = open(logs[svc.name], "w")  # noqa: SIM115 - closed in the finally below
            files.append(out)
            running[svc.name] = (subprocess.Popen(svc.argv, cwd=REPO, env=env, stdout=out,
                                                  stderr=subprocess.STDOUT, text=True),
                                 svc, env)
        assert gcs is not None, "no test service ran"
        assert gcs.returncode == 0, f"{gcs.stdout}{gcs.stderr}\n{all_logs()}"
        assert "gcs check passed: system" in gcs.stdout
        assert f"system {instance + 1} ACTIVE" in gcs.stdout
        for name, (proc, _svc, _env) in running.items():
            assert proc.poll() is None, f"{name} died: {log_of(name)}"
        assert f"listening on tcp/127.0.0.1:{router_port}" in log_of("zenoh-router")
    finally:
        for proc, _svc, _env in running.values():
            if proc.poll() is None:
                proc.kill()  # by PID
            proc.wait(timeout=10)
        for f in files:
            f.close()
