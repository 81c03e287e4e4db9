"""Run docker-compose.yml in real containers on podman, offline, and check it end to end.

    python scripts/containers/stack.py [--override FILE]... [--project NAME]

``make test-containers`` runs it after ``scripts/containers/prepare.sh`` has built the
project image. With podman's Docker-compatible API service (started here, stopped by its
PID) and Debian's docker-compose 1.29, on ``docker-compose.yml`` plus
``docker/offline/compose.yml`` (plus any ``--override``):

1. ``docker-compose config`` accepts the files (a broken file fails here);
2. ``up -d``: every long-running service runs and every healthcheck goes healthy;
3. ``--profile test up --exit-code-from gcs-check gcs-check`` exits 0 (the command of
   ``docs/containers.md``);
4. ``python -m gcs_tools learn`` over TCP 5760 (the published port) learns a gain;
5. ``down`` leaves no container, network or volume of the project.

Podman schedules healthchecks with systemd timers, and there is no systemd here: the
checks would stay "starting" and compose would wait forever. This harness therefore runs
each container's own healthcheck (``podman healthcheck run``) at the container's own
interval; podman applies its timeout, retries and start period as Docker would.

Exit 0 when every step passes; 1 with ``container test FAILED: <why>`` and the logs of
the failing services (and their last healthcheck outputs); 2 for bad arguments. The
engine not starting is a failure that says why, never a skip.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
COMPOSE_FILE = REPO / "docker-compose.yml"
OFFLINE_OVERRIDE = REPO / "docker" / "offline" / "compose.yml"
CONTAINERS_CONF = REPO / "docker" / "offline" / "containers.conf"
IMAGE = "localhost/hfa-sitl:latest"
PROJECT = "hfa-sitl-ci"
MAVLINK_URL = "tcp:127.0.0.1:5760"  # the autopilot's port as docker-compose.yml publishes it
TEST_SERVICE = "gcs-check"
PROJECT_LABEL = "com.docker.compose.project"
SERVICE_LABEL = "com.docker.compose.service"

API_START_S = 30.0
HEALTHY_S = 300.0
"""Up to every service healthy: the plant's start period is 60 s (numba compiles in a
fresh container), then 3 probes 15 s apart may fail before it is declared unhealthy."""
GCS_CHECK_S = 200.0  # the check's own timeout is 90 s (HFA_GCS_TIMEOUT_S)
LEARN_S = 240.0  # a learning run takes about 25 s of flight in real time
LEARN_TRIES = 10
"""The autopilot refuses to start learning until it has flown steadily for 1 s (as it
would for any ground station); right after the checks it may not have."""
DOWN_S = 120.0
LOG_TAIL = 200


class StackFailed(Exception):
    """A failed step: why, and which services' logs explain it (empty: all of them)."""

    def __init__(self, reason: str, services: Sequence[str] = ()):
        super().__init__(reason)
        self.services = tuple(services)
        self.reported = False  # reason and logs printed already


@dataclass
class Run:
    """One harness run: its files, project, API socket, and what it printed."""

    files: list[Path]
    project: str
    containers_conf: Path
    socket_path: Path | None = None
    durations: dict[str, float] = field(default_factory=dict)

    def env(self) -> dict[str, str]:
        """The environment of podman and compose: no HFA_* or COMPOSE_* of the caller, so
        the file's defaults apply as in a clean shell; the project's podman settings."""
        env = {k: v for k, v in os.environ.items()
               if not k.startswith(("HFA_", "COMPOSE_", "DOCKER_"))}
        env["CONTAINERS_CONF"] = str(self.containers_conf)
        if self.socket_path is not None:
            env["DOCKER_HOST"] = f"unix://{self.socket_path}"
        return env

    def compose_argv(self, *args: str) -> list[str]:
        files = [a for f in self.files for a in ("-f", str(f))]
        return ["docker-compose", "--ansi", "never", "-p", self.project, *files, *args]


def say(text: str) -> None:
    print(f"containers: {text}", flush=True)


def run_cmd(argv: Sequence[str], env: dict[str, str], timeout_s: float,
            what: str) -> subprocess.CompletedProcess:
    """Run ``argv`` with output captured; a timeout is a failure naming ``what``."""
    try:
        return subprocess.run(list(argv), cwd=REPO, env=env, capture_output=True, text=True,
                              timeout=timeout_s)
    except subprocess.TimeoutExpired as exc:
        out = (exc.stdout or b"") + (exc.stderr or b"")
        text = out.decode(errors="replace") if isinstance(out, bytes) else out
        raise StackFailed(f"{what} did not finish in {timeout_s:.0f} s:\n{text[-3000:]}") from exc


def compose(run: Run, *args: str, timeout_s: float, what: str) -> subprocess.CompletedProcess:
    return run_cmd(run.compose_argv(*args), run.env(), timeout_s, what)


# --- the engine --------------------------------------------------------------------------

def check_engine(run: Run) -> None:
    """podman and docker-compose present, podman able to start, the project image built."""
    for tool in ("podman", "docker-compose"):
        if shutil.which(tool) is None:
            raise StackFailed(f"{tool} is not installed (scripts/containers/prepare.sh "
                              "installs it: make test-containers)")
    info = run_cmd(["podman", "info", "--format", "{{.Host.OCIRuntime.Name}}"], run.env(),
                   60, "podman info")
    if info.returncode != 0:
        raise StackFailed(f"podman cannot start (CONTAINERS_CONF={run.containers_conf}): "
                          f"{(info.stderr or info.stdout).strip()}")
    image = run_cmd(["podman", "image", "exists", IMAGE], run.env(), 60, "podman image exists")
    if image.returncode != 0:
        raise StackFailed(f"image {IMAGE} not built: run scripts/containers/prepare.sh")


def _ping(path: Path) -> bool:
    """The API answers GET /_ping with OK."""
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
            s.settimeout(2.0)
            s.connect(str(path))
            s.sendall(b"GET /_ping HTTP/1.0\r\nHost: podman\r\n\r\n")
            return b"OK" in s.recv(4096)
    except OSError:
        return False


@contextmanager
def api_service(run: Run) -> Iterator[int]:
    """podman's Docker-compatible API on a socket of this run; stopped by its PID on exit."""
    # The socket directory must exist first; a directory of our own, so that two runs
    # (or a developer's podman.socket) never share a socket.
    base = Path("/run") if os.access("/run", os.W_OK) else Path(tempfile.gettempdir())
    workdir = Path(tempfile.mkdtemp(prefix="hfa-podman-", dir=base))
    run.socket_path = workdir / "podman.sock"
    log_path = workdir / "service.log"
    with open(log_path, "w") as log:
        proc = subprocess.Popen(
            ["podman", "system", "service", "--time=0", f"unix://{run.socket_path}"],
            cwd=REPO, env=run.env(), stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + API_START_S
        while not _ping(run.socket_path):
            if proc.poll() is not None:
                raise StackFailed(f"podman API service exited with {proc.returncode}: "
                                  f"{log_path.read_text()[-2000:]}")
            if time.monotonic() > deadline:
                raise StackFailed(f"podman API service not answering on {run.socket_path} "
                                  f"after {API_START_S:.0f} s: {log_path.read_text()[-2000:]}")
            time.sleep(0.2)
        say(f"podman API service PID {proc.pid} on {run.socket_path}")
        yield proc.pid
    finally:
        stop_by_pid(proc, "podman API service")
        shutil.rmtree(workdir, ignore_errors=True)
        run.socket_path = None


def stop_by_pid(proc: subprocess.Popen, what: str) -> None:
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
    say(f"{what} PID {proc.pid} stopped (exit {proc.returncode})")


# --- containers and their health ---------------------------------------------------------

@dataclass
class Container:
    name: str
    service: str
    status: str  # running, exited, ...
    exit_code: int
    health: str  # "" (no healthcheck), starting, healthy, unhealthy
    interval_s: float
    timeout_s: float
    health_log: list[str]


def containers(run: Run, all_states: bool = True) -> list[Container]:
    """The project's containers, from podman (label com.docker.compose.project)."""
    ps = run_cmd(["podman", "ps", *(["-a"] if all_states else []), "--filter",
                  f"label={PROJECT_LABEL}={run.project}", "--format", "{{.ID}}"],
                 run.env(), 60, "podman ps")
    ids = ps.stdout.split()
    if ps.returncode != 0 or not ids:
        return []
    inspect = run_cmd(["podman", "inspect", "--type", "container", *ids], run.env(), 60,
                      "podman inspect")
    if inspect.returncode != 0:  # a container removed between ps and inspect
        return []
    out = []
    for c in json.loads(inspect.stdout):
        state = c.get("State") or {}
        health = state.get("Health") or state.get("Healthcheck") or {}
        check = (c.get("Config") or {}).get("Healthcheck") or {}
        has_check = bool(check.get("Test")) and check["Test"][0] != "NONE"
        out.append(Container(
            name=c["Name"].lstrip("/"),
            service=(c.get("Config") or {}).get("Labels", {}).get(SERVICE_LABEL, "?"),
            status=state.get("Status", "?"),
            exit_code=int(state.get("ExitCode", 0)),
            health=(health.get("Status") or "starting") if has_check else "",
            interval_s=(check.get("Interval") or 30e9) / 1e9,
            timeout_s=(check.get("Timeout") or 30e9) / 1e9,
            health_log=[f"exit {h.get('ExitCode')}: {str(h.get('Output', '')).strip()}"
                        for h in (health.get("Log") or [])[-3:]]))
    return out


class HealthDriver:
    """Runs each running container's healthcheck at its own interval, until stopped.

    Stands in for the systemd timers podman would use (there is no systemd here); the
    check itself, its timeout, retries and start period are podman's.
    """

    def __init__(self, run: Run, max_s: float):
        self._run = run
        self._max_s = max_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="health-driver", daemon=True)

    def __enter__(self) -> HealthDriver:
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=60)

    def _loop(self) -> None:
        due: dict[str, float] = {}
        deadline = time.monotonic() + self._max_s
        while not self._stop.is_set() and time.monotonic() < deadline:
            for c in containers(self._run, all_states=False):
                if not c.health or time.monotonic() < due.get(c.name, 0.0):
                    continue
                due[c.name] = time.monotonic() + c.interval_s
                try:  # exit status 1 is "unhealthy", recorded by podman in the container
                    subprocess.run(["podman", "healthcheck", "run", c.name], cwd=REPO,
                                   env=self._run.env(), capture_output=True,
                                   timeout=c.timeout_s + 30)
                except subprocess.TimeoutExpired:
                    pass  # podman's own timeout marks the probe failed
            self._stop.wait(1.0)


def wait_healthy(run: Run, timeout_s: float) -> list[Container]:
    """Every container of the project running, and healthy where it has a healthcheck."""
    deadline = time.monotonic() + timeout_s
    while True:
        cs = containers(run)
        if not cs:
            raise StackFailed("no container of the project is running after `up`")
        for c in cs:
            if c.status != "running":
                raise StackFailed(f"{c.service} is {c.status} (exit code {c.exit_code})",
                                  [c.service])
            if c.health == "unhealthy":
                raise StackFailed(f"{c.service} failed its healthcheck: "
                                  + " | ".join(c.health_log), [c.service])
        waiting = [c for c in cs if c.health not in ("", "healthy")]
        if not waiting:
            return cs
        if time.monotonic() > deadline:
            raise StackFailed("not healthy after {:.0f} s: {}".format(
                timeout_s, ", ".join(f"{c.service} ({c.health})" for c in waiting)),
                [c.service for c in waiting])
        time.sleep(2.0)


def failing_services(run: Run) -> list[str]:
    """Services whose container is unhealthy, or stopped with a non-zero exit code."""
    return [c.service for c in containers(run)
            if c.health == "unhealthy" or (c.status != "running" and c.exit_code != 0)]


def print_logs(run: Run, services: Sequence[str]) -> None:
    """The logs (and last healthcheck outputs) of ``services``, or of every service."""
    by_service = {c.service: c for c in containers(run)}
    names = [s for s in services if s in by_service] or sorted(by_service)
    if not names:
        print("(no container of the project left to show logs of)", flush=True)
    for name in names:
        logs = compose(run, "logs", "--no-color", "--tail", str(LOG_TAIL), name,
                       timeout_s=60, what=f"logs of {name}")
        c = by_service[name]
        print(f"----- logs of {name} ({c.status}"
              f"{', ' + c.health if c.health else ''}) -----", flush=True)
        print((logs.stdout + logs.stderr).rstrip(), flush=True)
        for line in c.health_log:
            print(f"  healthcheck: {line}", flush=True)


# --- the steps ---------------------------------------------------------------------------

@contextmanager
def timed(run: Run, step: str) -> Iterator[None]:
    start = time.monotonic()
    yield
    run.durations[step] = time.monotonic() - start
    say(f"{step}: ok ({run.durations[step]:.1f} s)")


def validate(run: Run) -> None:
    """``docker-compose config``: the files are valid for a real compose implementation."""
    out = compose(run, "--profile", "test", "config", "--quiet", timeout_s=60,
                  what="docker-compose config")
    if out.returncode != 0:
        raise StackFailed(f"docker-compose rejected the compose files: {out.stderr.strip()}")


def down(run: Run) -> None:
    """``down`` (containers, network, volumes), then nothing of the project is left."""
    out = compose(run, "--profile", "test", "down", "--volumes", "--remove-orphans",
                  "--timeout", "10", timeout_s=DOWN_S, what="docker-compose down")
    if out.returncode != 0:
        raise StackFailed(f"docker-compose down failed: {out.stderr.strip()[-2000:]}")
    left = [c.name for c in containers(run)]
    nets = run_cmd(["podman", "network", "ls", "--format", "{{.Name}}"], run.env(), 60,
                   "podman network ls").stdout.split()
    vols = run_cmd(["podman", "volume", "ls", "--format", "{{.Name}}"], run.env(), 60,
                   "podman volume ls").stdout.split()
    compose_prefix = run.project.replace("-", "") + "_"  # compose 1.29 may drop dashes
    left += [f"network {n}" for n in nets if n.startswith((run.project + "_", compose_prefix))]
    left += [f"volume {v}" for v in vols if v.startswith((run.project + "_", compose_prefix))]
    if left:
        raise StackFailed(f"docker-compose down left {', '.join(left)}")


def up(run: Run) -> list[Container]:
    # compose itself waits for `condition: service_healthy` before starting dependents
    # (and fails when a dependency turns unhealthy); then every service must be healthy.
    out = compose(run, "up", "-d", "--no-build", timeout_s=HEALTHY_S, what="docker-compose up")
    if out.returncode != 0:
        raise StackFailed(f"docker-compose up failed: {out.stderr.strip()[-2000:]}",
                          failing_services(run))
    return wait_healthy(run, HEALTHY_S)


def gcs_check(run: Run) -> str:
    out = compose(run, "--profile", "test", "up", "--no-build", "--exit-code-from",
                  TEST_SERVICE, TEST_SERVICE, timeout_s=GCS_CHECK_S, what=TEST_SERVICE)
    text = out.stdout + out.stderr
    if out.returncode != 0:
        raise StackFailed(f"{TEST_SERVICE} exited with {out.returncode}:\n{text.strip()}",
                          [TEST_SERVICE, "autopilot"])
    lines = [ln for ln in text.splitlines() if "gcs check passed" in ln]
    if not lines:
        raise StackFailed(f"{TEST_SERVICE} exited 0 without its pass line:\n{text.strip()}",
                          [TEST_SERVICE])
    return lines[-1].split("|", 1)[-1].strip()


def learn(run: Run, url: str) -> str:
    """``python -m gcs_tools learn`` from the host, against the containerised autopilot."""
    argv = [sys.executable, "-m", "gcs_tools", "learn", "--connect", url,
            "--timeout", str(int(LEARN_S - 30))]
    env = {k: v for k, v in os.environ.items() if not k.startswith("HFA_")}
    env["PYTHONPATH"] = str(REPO)
    text = ""
    for attempt in range(1, LEARN_TRIES + 1):
        out = run_cmd(argv, env, LEARN_S, "gcs_tools learn")
        text = out.stdout + out.stderr
        if out.returncode == 0 and "learning finished: ACCEPTED" in text:
            gain = text[text.index("learned gain K"):].strip()
            return f"learned after {attempt} attempt(s):\n{gain}"
        if "not steady" not in text:
            break
        time.sleep(3.0)
    raise StackFailed(f"gcs_tools learn over {url} failed (exit {out.returncode}):\n"
                      f"{text.strip()[-3000:]}", ["autopilot", "plant"])


def run_stack(run: Run, mavlink_url: str) -> None:
    with timed(run, "compose files valid"):
        validate(run)
    check_engine(run)
    with api_service(run):
        passed = False
        try:
            # A run killed before its `down` leaves containers that `up` would reuse.
            stale = containers(run)
            if stale:
                say(f"removing {len(stale)} container(s) left by an earlier run")
                down(run)
            with HealthDriver(run, HEALTHY_S + GCS_CHECK_S + LEARN_S * 2):
                with timed(run, "up, every healthcheck healthy"):
                    cs = up(run)
                say("healthy: " + ", ".join(f"{c.service} ({c.health or 'running'})"
                                            for c in cs))
                with timed(run, f"{TEST_SERVICE} (profile test) exit 0"):
                    say(gcs_check(run))
                with timed(run, f"gcs_tools learn over {mavlink_url}"):
                    print(learn(run, mavlink_url), flush=True)
            passed = True
        except StackFailed as exc:
            print(f"container test FAILED: {exc}", flush=True)
            exc.reported = True
            print_logs(run, exc.services)
            raise
        finally:
            if not passed:  # a failure, or interrupted (SIGINT/SIGTERM): clean up anyway
                try:
                    down(run)
                    say("down after the failure: nothing left")
                except StackFailed as down_exc:
                    print(f"containers: also: {down_exc}", flush=True)
        with timed(run, "down, nothing left"):
            down(run)


def _exit_on_sigterm(_signum: int, _frame: object) -> None:
    # CI stops a run that overstays with SIGTERM: unwind through the `finally` blocks, so
    # the containers go down and the API service is stopped by its PID.
    raise SystemExit(143)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python scripts/containers/stack.py",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--override", action="append", default=[], type=Path, metavar="FILE",
                   help="another compose file after docker/offline/compose.yml (repeatable)")
    p.add_argument("--project", default=PROJECT, help=f"compose project name ({PROJECT})")
    p.add_argument("--containers-conf", type=Path, default=CONTAINERS_CONF, metavar="FILE",
                   help="podman's settings (default docker/offline/containers.conf)")
    p.add_argument("--mavlink-url", default=MAVLINK_URL, help=f"for learn ({MAVLINK_URL})")
    args = p.parse_args(argv)
    for path in [*args.override, args.containers_conf]:
        if not path.is_file():
            p.error(f"{path}: no such file")
    run = Run(files=[COMPOSE_FILE, OFFLINE_OVERRIDE, *(f.resolve() for f in args.override)],
              project=args.project, containers_conf=args.containers_conf.resolve())
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    start = time.monotonic()
    try:
        run_stack(run, args.mavlink_url)
    except StackFailed as exc:
        if not exc.reported:
            print(f"container test FAILED: {exc}", flush=True)
        print(f"container test FAILED after {time.monotonic() - start:.0f} s",
              file=sys.stderr, flush=True)
        return 1
    say(f"passed in {time.monotonic() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
