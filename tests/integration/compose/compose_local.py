"""docker-compose.yml without a Docker engine: resolve it with a real compose, run it locally.

- :func:`compose_tool` finds ``docker-compose`` (installing it with
  ``scripts/install-test-deps.sh`` if missing) and :func:`resolved_config` returns
  the file as that implementation resolves it (``docker-compose config``: anchors
  merged, ``${VAR:-default}`` interpolated), read as JSON through the tool's own
  Python (which has PyYAML; the project venv does not).
- :func:`local_services` turns each service into a local process spec: its own
  ``command`` and ``environment``, with service host names mapped to 127.0.0.1,
  published/internal ports remapped through ``port_map``, container paths of its
  volumes mapped to local directories, and ``python`` the test's interpreter.
  The eclipse/zenoh router image is replaced by ``python -m hfa_bus router`` with
  the listen endpoints of the config file the service mounts.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
COMPOSE_FILE = REPO / "docker-compose.yml"
INSTALL_SCRIPT = REPO / "scripts" / "install-test-deps.sh"
APP_DIR = "/app"  # WORKDIR of the Dockerfile: the repository root locally
ZENOH_IMAGE = "eclipse/zenoh"


def compose_tool() -> str:
    """Path of ``docker-compose``, installed through the project's script if missing."""
    tool = shutil.which("docker-compose")
    if tool is None:
        subprocess.run(["bash", str(INSTALL_SCRIPT)], check=True, timeout=600)
        tool = shutil.which("docker-compose")
    assert tool is not None, "scripts/install-test-deps.sh did not provide docker-compose"
    return tool


def run_compose(*args: str, compose_file: Path = COMPOSE_FILE,
                overrides: tuple[Path, ...] = ()) -> subprocess.CompletedProcess:
    """``docker-compose -f FILE [-f OVERRIDE]... ARGS`` with a clean HFA_* environment."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("HFA_")}
    files = [a for f in (compose_file, *overrides) for a in ("-f", str(f))]
    return subprocess.run([compose_tool(), *files, *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=120)


def _tool_python(tool: str) -> str:
    """The interpreter of the compose tool (its shebang), which ships PyYAML."""
    first = Path(tool).read_text(errors="replace").splitlines()[0]
    assert first.startswith("#!"), f"{tool} is not a script: cannot find its Python"
    return first[2:].strip().split()[0]


def resolved_config(*profiles: str, overrides: tuple[Path, ...] = ()) -> dict:
    """The compose file (with ``overrides``) as resolved by ``docker-compose config``."""
    args = [a for p in profiles for a in ("--profile", p)]
    out = run_compose(*args, "config", overrides=overrides)
    assert out.returncode == 0, out.stderr
    to_json = "import json, sys, yaml; json.dump(yaml.safe_load(sys.stdin), sys.stdout)"
    conv = subprocess.run([_tool_python(compose_tool()), "-c", to_json], input=out.stdout,
                          capture_output=True, text=True, timeout=60, check=True)
    return json.loads(conv.stdout)


@dataclass
class LocalService:
    """How to run one compose service as a local process."""

    name: str
    argv: list[str]
    env: dict[str, str]
    healthcheck: list[str] | None
    depends_on: dict[str, str] = field(default_factory=dict)
    """dependency -> condition (``service_started`` / ``service_healthy``)."""
    profiles: tuple[str, ...] = ()


def _rewrite(text: str, hosts: list[str], port_map: dict[int, int],
             paths: dict[str, str]) -> str:
    for container_path, local in sorted(paths.items(), key=lambda kv: -len(kv[0])):
        if text == container_path or text.startswith(container_path + "/"):
            text = local + text[len(container_path):]
    for host in hosts:  # tcp/plant:7447, tcp:autopilot:5760, autopilot:5760
        text = re.sub(rf"(^|[/:@]){re.escape(host)}(?=:\d)", r"\g<1>127.0.0.1", text)
    text = text.replace("0.0.0.0", "127.0.0.1")  # servers listen on loopback only here

    def port(m: re.Match) -> str:
        p = int(m.group(2))
        return f"{m.group(1)}{port_map.get(p, p)}"

    return re.sub(r"(127\.0\.0\.1:)(\d+)", port, text)


def volume_mounts(service: dict) -> list[tuple[str, str, bool]]:
    """(source, target, read_only) of each volume, short (1.29) or long (v2) syntax."""
    out = []
    for vol in service.get("volumes", []):
        if isinstance(vol, dict):
            out.append((vol["source"], vol["target"], bool(vol.get("read_only"))))
        else:
            parts = vol.split(":")
            out.append((parts[0], parts[1], len(parts) > 2 and "ro" in parts[2].split(",")))
    return out


def _volume_paths(service: dict, scratch: Path, name: str) -> dict[str, str]:
    out = {}
    for src, dst, _ro in volume_mounts(service):
        if src.startswith(("/", ".")):
            out[dst] = str((REPO / src).resolve()) if src.startswith(".") else src
        else:  # a named volume: a fresh local directory
            local = scratch / name / src
            local.mkdir(parents=True, exist_ok=True)
            out[dst] = str(local)
    out.setdefault(APP_DIR, str(REPO))
    return out


def _zenoh_router(service: dict, paths: dict[str, str], rewrite) -> list[str]:
    """``python -m hfa_bus router`` listening where the mounted zenohd config says."""
    import zenoh

    args = service.get("command") or []
    config_path = args[args.index("--config") + 1]
    local = paths.get(config_path)
    assert local, f"router config {config_path} is not mounted from the repository"
    conf = zenoh.Config.from_file(local)
    endpoints = json.loads(conf.get_json("listen/endpoints"))
    argv = [sys.executable, "-m", "hfa_bus", "router"]
    for ep in endpoints:
        argv += ["--listen", rewrite(ep)]
    return argv


def local_services(config: dict, port_map: dict[int, int], scratch: Path,
                   extra_env: dict[str, dict[str, str]] | None = None) -> list[LocalService]:
    """Every service of ``config`` as a :class:`LocalService`, in dependency order."""
    services = config["services"]
    hosts = list(services)
    result: dict[str, LocalService] = {}
    for name, svc in services.items():
        paths = _volume_paths(svc, scratch, name)

        def rewrite(text: str, _paths=paths) -> str:
            return _rewrite(str(text), hosts, port_map, _paths)

        env = {k: rewrite(v) for k, v in (svc.get("environment") or {}).items()}
        env.update((extra_env or {}).get(name, {}))
        health = None
        if svc.get("image", "").split(":")[0] == ZENOH_IMAGE:
            argv = _zenoh_router(svc, paths, rewrite)
            # its image probes the REST plugin with wget; locally: the listener accepts
            listen = argv[argv.index("--listen") + 1].split("/", 1)[1]
            health = [sys.executable, "docker/healthcheck.py", "tcp", listen]
        else:
            command = svc.get("command")
            assert isinstance(command, list), f"{name}: use the exec form for command"
            argv = [rewrite(a) for a in command]
            if argv[0] == "python":
                argv[0] = sys.executable
        test = (svc.get("healthcheck") or {}).get("test")
        if test and test[0] == "CMD" and test[1] == "python":
            health = [sys.executable] + [rewrite(a) for a in test[2:]]
        deps = svc.get("depends_on") or {}
        if isinstance(deps, list):
            deps = dict.fromkeys(deps, "service_started")
        else:
            deps = {d: c.get("condition", "service_started") for d, c in deps.items()}
        result[name] = LocalService(name, argv, env, health, deps,
                                    tuple(svc.get("profiles") or ()))
    ordered: list[LocalService] = []

    def visit(n: str, seen: tuple[str, ...] = ()) -> None:
        assert n not in seen, f"dependency cycle through {n}"
        if any(s.name == n for s in ordered):
            return
        for d in result[n].depends_on:
            visit(d, seen + (n,))
        ordered.append(result[n])

    for n in result:
        visit(n)
    return ordered


def base_env() -> dict[str, str]:
    """The test's environment without HFA_* (a container starts with none of them)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("HFA_")}
    env.update(PYTHONPATH=str(REPO), PYTHONUNBUFFERED="1")
    return env
