"""ZenohConfig validation and translation to a zenoh.Config (no session is opened)."""

from __future__ import annotations

import json

import pytest

from hfa_bus import BusOpenError, ZenohConfig
from hfa_bus.zenoh_bus import open_with_retry


def _get(conf, key):
    value = conf.get_json(key)
    return json.loads(value) if isinstance(value, str) else value


def test_default_is_a_loopback_friendly_peer_with_short_lease():
    conf = ZenohConfig().to_zenoh()
    assert _get(conf, "mode") == "peer"
    assert _get(conf, "scouting/multicast/enabled") is False
    assert _get(conf, "listen/endpoints") == []  # zenoh's own default is tcp/[::]:0
    assert _get(conf, "transport/link/tx/lease") == 1000
    assert _get(conf, "connect/retry")["period_max_ms"] == 500


def test_endpoints_and_mode_are_passed_through():
    cfg = ZenohConfig(mode="client", connect=["tcp/127.0.0.1:7500"])
    conf = cfg.to_zenoh()
    assert _get(conf, "mode") == "client"
    assert _get(conf, "connect/endpoints") == ["tcp/127.0.0.1:7500"]
    assert cfg.connect == ("tcp/127.0.0.1:7500",)  # lists are frozen into tuples


@pytest.mark.parametrize("kwargs, match", [
    ({"mode": "broker"}, "mode"),
    ({"mode": "client"}, "client mode needs"),
    ({"listen": ("7447",)}, "bad zenoh endpoint"),
    ({"lease_ms": 10}, "lease_ms"),
    ({"retry_max_ms": 0}, "retry_max_ms"),
])
def test_invalid_configs_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ZenohConfig(**kwargs)


def test_from_env_reads_mode_and_comma_separated_endpoints():
    cfg = ZenohConfig.from_env({"HFA_ZENOH_MODE": "client",
                                "HFA_ZENOH_CONNECT": "tcp/router:7447, tcp/127.0.0.1:7448"})
    assert cfg.mode == "client"
    assert cfg.connect == ("tcp/router:7447", "tcp/127.0.0.1:7448")
    assert ZenohConfig.from_env({}) == ZenohConfig()


def test_open_with_retry_gives_up_at_the_deadline_with_a_clear_error(monkeypatch):
    from hfa_bus import zenoh_bus

    attempts = []

    def refuse(config, delivery):
        attempts.append(config)
        raise BusOpenError("no router")

    monkeypatch.setattr(zenoh_bus.ZenohBus, "open", staticmethod(refuse))
    now = [0.0]
    with pytest.raises(BusOpenError, match="gave up after 1 s"):
        open_with_retry(ZenohConfig(), 1.0, retry_interval_s=0.25, clock=lambda: now[0],
                        sleep=lambda dt: now.__setitem__(0, now[0] + dt))
    assert len(attempts) == 5  # t = 0, 0.25, 0.5, 0.75, 1.0; one more would pass the deadline
