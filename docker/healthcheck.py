"""Container healthchecks that need nothing but the project image (exit 0 healthy, 1 not).

    python docker/healthcheck.py tcp HOST:PORT       # a TCP server accepts connections
    python docker/healthcheck.py alive ROLE          # liveliness token alive/ROLE on the bus

``alive`` joins the bus as configured by ``HFA_ZENOH_*`` and ``HFA_VEHICLE``, like the
service it checks, and waits up to 3 s for the token.
"""

from __future__ import annotations

import socket
import sys
import threading


def tcp(target: str) -> bool:
    host, _, port = target.rpartition(":")
    try:
        socket.create_connection((host, int(port)), timeout=2.0).close()
    except (OSError, ValueError):
        return False
    return True


def alive(role: str, timeout_s: float = 3.0) -> bool:
    import os

    from hfa_bus import Keys, ZenohConfig, open_with_retry

    keys = Keys(os.environ.get("HFA_VEHICLE", "vfa1"))
    seen = threading.Event()
    with open_with_retry(ZenohConfig.from_env(), timeout_s=timeout_s) as bus:
        bus.watch_liveliness(keys.alive(role), lambda _k, up: up and seen.set())
        return seen.wait(timeout_s)


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] not in ("tcp", "alive"):
        print("usage: healthcheck.py tcp HOST:PORT | alive ROLE", file=sys.stderr)
        return 2
    ok = tcp(argv[1]) if argv[0] == "tcp" else alive(argv[1])
    print(f"{argv[0]} {argv[1]}: {'healthy' if ok else 'unhealthy'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
