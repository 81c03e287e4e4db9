"""A zenoh router in a Python process (there is no ``zenohd`` on PyPI).

``python -m hfa_bus router --listen tcp/127.0.0.1:7447`` opens a session in
router mode and keeps it open until SIGINT or SIGTERM. Client sessions
(``ZenohConfig(mode="client", connect=(endpoint,))``) and peers route through it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence

from hfa_bus.stopping import SERVICE_EXIT_AFTER_S, StopSignals
from hfa_bus.zenoh_bus import DEFAULT_ENDPOINT, ZenohBus, ZenohConfig


def router_config(listen: Sequence[str] = (DEFAULT_ENDPOINT,),
                  connect: Sequence[str] = ()) -> ZenohConfig:
    """Router-mode configuration listening on ``listen`` (and meshing with ``connect``)."""
    return ZenohConfig(mode="router", listen=tuple(listen), connect=tuple(connect))


def run_router(config: ZenohConfig, stop: threading.Event,
               on_ready: Callable[[], None] = lambda: None) -> None:
    """Open the router session, call ``on_ready()``, and block until ``stop`` is set."""
    with ZenohBus.open(config):
        on_ready()
        while not stop.wait(0.5):
            pass


def serve_until_signal(config: ZenohConfig, announce: Callable[[str], None] = print, *,
                       keep_handlers: bool = False) -> None:
    """Run a router until SIGINT or SIGTERM (main thread only).

    The previous signal handlers are put back afterwards unless ``keep_handlers`` (the
    command line keeps them to its exit, so a late signal meets no default handler).
    """
    stop = threading.Event()
    # The handler must not set the Event itself: the main thread may be inside its wait
    # (see hfa_bus.stopping).
    stops = StopSignals(exit_after_s=SERVICE_EXIT_AFTER_S, prog="hfa_bus router").install()
    stops.add(stop.set)
    try:
        run_router(config, stop, lambda: announce(
            f"hfa_bus router listening on {', '.join(config.listen)}"))
    finally:
        if not keep_handlers:
            stops.uninstall()
