"""``python -m autopilot fleet --vehicles N``: N vehicles on loopback, one zenoh router.

Starts a router (``python -m hfa_bus router``), then for each vehicle k = 1..N a plant
(``plant_sim run --vehicle vfaK``, real time) and an autopilot (``autopilot run --vehicle
vfaK``), all zenoh clients of the router, each vehicle with its own name, MAVLink system id
and ports (:func:`fleet_instances`: the MAVLink instance rule, instances chosen so that no
two vehicles share a port), and its own state directory. Prints how to reach each vehicle.
Ctrl-C (SIGINT) or SIGTERM stops every child by its PID; a child whose parent dies gets
SIGTERM from the kernel (Linux PR_SET_PDEATHSIG).

Across hosts: ``--role plants`` or ``--role autopilots`` starts only that half, and
``--router-connect EP`` meshes this host's router with another host's (the zenoh routers
route between them; nothing of ours relays).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from autopilot.mavlink.links import LinkPlan
from hfa_bus.stopping import die_with_parent

FORBIDDEN_INSTANCE_GAPS = frozenset({1, 10, 11, 29, 30, 40})
"""Instance N binds 18570+N and 14580+N and sends to 14550+N, 14540+N and 14551+N
(:class:`autopilot.mavlink.links.LinkPlan`): two instances these far apart share a port."""
CHILD_STOP_S = 1.5
READY_TIMEOUT_S = 120.0
"""How long the fleet waits for every child to say it is up before it prints the table."""
READY_MARKS = {"router": "router", "plant": " running (", "autopilot": "MAVLink system id"}
"""What each kind of child prints (in its log) once it serves."""


@dataclass(frozen=True)
class Vehicle:
    """One vehicle of the fleet: its bus name and its MAVLink link plan."""

    name: str
    plan: LinkPlan

    @property
    def instance(self) -> int:
        return self.plan.instance

    @property
    def system_id(self) -> int:
        return self.plan.system_id

    @property
    def tcp_port(self) -> int:
        return self.plan.tcp_port

    def udp_peer_port(self, link: str) -> int:
        return next(u.peer_port for u in self.plan.udp if u.name == link)


def fleet_instances(n: int, first: int = 0) -> list[int]:
    """``n`` MAVLink instances from ``first`` upwards, no two sharing a port."""
    if n < 1:
        raise ValueError(f"a fleet needs at least one vehicle, got {n}")
    out: list[int] = []
    k = first
    while len(out) < n:
        if all(abs(k - j) not in FORBIDDEN_INSTANCE_GAPS for j in out):
            out.append(k)
        k += 1
    return out


def vehicles(n: int, first_instance: int = 0, prefix: str = "vfa") -> list[Vehicle]:
    """``n`` vehicles ``vfa1..vfaN`` on instances from ``first_instance`` (ValueError when
    they do not fit below instance 253, system id 254)."""
    return [Vehicle(f"{prefix}{k + 1}", LinkPlan.for_instance(inst))
            for k, inst in enumerate(fleet_instances(n, first_instance))]


def connect_table(fleet: list[Vehicle]) -> str:
    """How to reach each vehicle (the MAVLink instance rule, ``LinkPlan``)."""
    rows = ["vehicle  sysid  instance  MAVProxy/QGC (GCS link)   MAVSDK (API link)"
            "            TCP (MAVProxy, pymavlink, hfa-gcs)",
            *(f"{v.name:<8} {v.system_id:>5}  {v.instance:>8}  "
              f"udpin:127.0.0.1:{v.udp_peer_port('gcs'):<8} "
              f"udpin://0.0.0.0:{v.udp_peer_port('api'):<8}  tcp:127.0.0.1:{v.tcp_port}"
              f"   (hfa-gcs --instance {v.instance})" for v in fleet)]
    return "\n".join(rows)


def _spawn(argv: list[str], log_path: Path) -> subprocess.Popen:
    """A child ``python argv`` writing to ``log_path``, dying with this process."""
    with open(log_path, "w") as log:  # the child keeps its own copy of the descriptor
        return subprocess.Popen([sys.executable, *argv], stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL,
                                env=dict(os.environ, PYTHONUNBUFFERED="1"),
                                preexec_fn=die_with_parent
                                if sys.platform.startswith("linux") else None)


def run_fleet(args, install_stop_signals) -> int:
    """Start the router and the vehicles; block until a stop signal; stop them all."""
    try:
        fleet = vehicles(args.vehicles, args.first_instance)
    except ValueError as exc:
        print(f"python -m autopilot fleet: error: {exc}", file=sys.stderr)
        return 2
    stops = install_stop_signals()
    state = Path(args.state_dir)
    logs = state / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    host = getattr(args, "router_host", "127.0.0.1")
    router_ep = f"tcp/{host}:{args.router_port}"
    local_ep = f"tcp/{'127.0.0.1' if host in ('0.0.0.0', '::') else host}:{args.router_port}"
    children: list[subprocess.Popen] = []
    labels: dict[int, str] = {}

    def start(label: str, argv: list[str]) -> None:
        if not stops.requested:  # a signal during start-up: start nothing more
            c = _spawn(argv, logs / f"{label}.log")
            children.append(c)
            labels[c.pid] = label

    def stop_all() -> None:
        for c in children:
            if c.poll() is None:
                c.terminate()

    stops.add(stop_all)
    try:
        router_argv = ["-m", "hfa_bus", "router", "--listen", router_ep]
        for ep in args.router_connect:
            router_argv += ["--connect", ep]
        start("router", router_argv)
        client = ["--zenoh-mode", "client", "--connect", local_ep]
        for v in fleet:
            if args.role in ("all", "plants"):
                start(f"{v.name}-plant",
                      ["-m", "plant_sim", "run", "--vehicle", v.name, "--sync", "realtime",
                       "--measurement", "full" if (args.algorithm or 1) == 1 else "output",
                       *client])
            if args.role in ("all", "autopilots"):
                argv = ["-m", "autopilot", "run", "--vehicle", v.name, "--instance",
                        str(v.instance), "--state-dir", str(state / v.name), *client]
                if args.algorithm:
                    argv += ["--algorithm", str(args.algorithm)]
                start(f"{v.name}-autopilot", argv)
        pending = dict(labels)  # pid -> label, until its log shows it serves
        deadline = time.monotonic() + READY_TIMEOUT_S
        while pending and not stops.requested and time.monotonic() < deadline:
            for c in children:
                label = pending.get(c.pid)
                if label is None:
                    continue
                if c.poll() is not None:
                    print(f"python -m autopilot fleet: {label} exited with {c.returncode} "
                          f"while starting (see {logs / (label + '.log')})", file=sys.stderr)
                    return 1
                mark = READY_MARKS[label.rsplit("-", 1)[-1] if "-" in label else label]
                try:
                    if mark in (logs / f"{label}.log").read_text(errors="replace"):
                        del pending[c.pid]
                except OSError:
                    pass
            time.sleep(0.1)
        if stops.requested:
            return 0
        if pending:
            print(f"python -m autopilot fleet: not up after {READY_TIMEOUT_S:.0f} s: "
                  f"{', '.join(sorted(pending.values()))}; starting anyway", file=sys.stderr)
        print(f"HFA SITL fleet: {len(fleet)} vehicles ({args.role}), zenoh router {router_ep}"
              f"{' meshed with ' + ', '.join(args.router_connect) if args.router_connect else ''}"
              f"; logs in {logs}", flush=True)
        if args.role != "plants":
            print(connect_table(fleet), flush=True)
        print("Ctrl-C to stop.", flush=True)
        while not stops.requested:
            dead = [c for c in children if c.poll() is not None]
            if dead:
                label = labels[dead[0].pid]
                print(f"python -m autopilot fleet: {label} exited with {dead[0].returncode}"
                      f" (see {logs / (label + '.log')}); stopping the fleet", file=sys.stderr)
                return 1
            time.sleep(0.2)
        return 0
    finally:
        stop_all()
        deadline = time.monotonic() + CHILD_STOP_S
        for c in children:
            try:
                c.wait(timeout=max(deadline - time.monotonic(), 0.01))
            except subprocess.TimeoutExpired:
                c.kill()
                c.wait()
