"""``python -m hfa_bus router``: two client sessions talk through it; SIGTERM stops it."""

from __future__ import annotations

import queue
import signal
import time

import pytest

from hfa_bus import BusOpenError, Keys, ZenohConfig, open_with_retry
from tests.integration.bus.conftest import free_port

pytestmark = pytest.mark.integration
K = Keys("routed")


def test_two_clients_exchange_samples_and_liveliness_through_the_router(spawn):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = spawn(["-m", "hfa_bus", "router", "--listen", endpoint])
    client = ZenohConfig(mode="client", connect=(endpoint,))
    # Opened while the router process is still starting: open_with_retry must wait for it.
    a = open_with_retry(client, timeout_s=20.0)
    assert router.wait_line(10.0) == f"hfa_bus router listening on {endpoint}"
    b = open_with_retry(client, timeout_s=10.0)
    try:
        got: queue.SimpleQueue[tuple[str, bytes]] = queue.SimpleQueue()
        alive: queue.SimpleQueue[tuple[str, bool]] = queue.SimpleQueue()
        a.subscribe(K.sensors, lambda k, p: got.put((k, p)))
        a.watch_liveliness(K.alive_any, lambda k, v: alive.put((k, v)))
        token = b.declare_liveliness(K.alive_plant)
        assert alive.get(timeout=5.0) == (K.alive_plant, True)
        # The subscription travels to b through the router; retry the first sample until then.
        deadline = time.monotonic() + 5.0
        while True:
            b.publish(K.sensors, b"first")
            try:
                assert got.get(timeout=0.2) == (K.sensors, b"first")
                break
            except queue.Empty:
                assert time.monotonic() < deadline, "no sample through the router"
        for i in range(20):
            b.publish(K.sensors, bytes([i]) * 8)
            assert got.get(timeout=5.0) == (K.sensors, bytes([i]) * 8)
        token.close()
        assert alive.get(timeout=5.0) == (K.alive_plant, False)
    finally:
        a.close()
        b.close()
    router.proc.send_signal(signal.SIGTERM)
    assert router.proc.wait(timeout=10.0) == 0


def test_open_with_retry_fails_in_bounded_time_when_no_router_comes():
    client = ZenohConfig(mode="client", connect=(f"tcp/127.0.0.1:{free_port()}",))
    t0 = time.monotonic()
    with pytest.raises(BusOpenError, match="gave up after 0.5 s"):
        open_with_retry(client, timeout_s=0.5)
    assert time.monotonic() - t0 < 5.0
