"""A fake ground station for driving the pure endpoint: pymavlink codec, no sockets."""

from __future__ import annotations

import pytest

from autopilot.mavlink.codec import mavlink, new_mavlink, pack, parse
from autopilot.mavlink.endpoint import EndpointConfig, MavlinkEndpoint
from autopilot.mavlink.vehicle import FakeVehicle
from autopilot.parameters import ParameterStore

GCS_PEER = ("127.0.0.1", 14550)
API_PEER = ("127.0.0.1", 14540)


class Gcs:
    """One client on one link: sends messages into the endpoint and decodes what comes back."""

    def __init__(self, ep: MavlinkEndpoint, link: str, peer, sysid=255, compid=190):
        self.ep, self.link, self.peer = ep, link, peer
        self.tx = new_mavlink(sysid, compid)
        self.rx = new_mavlink(sysid, compid)
        self.sysid, self.compid = sysid, compid

    def decode(self, outgoing, peer_filter=True):
        msgs = []
        for o in outgoing:
            if o.link == self.link and (not peer_filter or o.peer in (self.peer, None)):
                msgs.extend(parse(self.rx, o.data)[0])
        return msgs

    def send(self, msg, now_s):
        out = self.ep.receive(self.link, self.peer, pack(self.tx, msg), now_s)
        return out, self.decode(out)

    def command(self, cmd, *params, now_s=1.0, target=(1, 1), confirmation=0):
        p = list(params) + [0.0] * (7 - len(params))
        return self.send(mavlink.MAVLink_command_long_message(
            target[0], target[1], cmd, confirmation, *p), now_s)[1]


class World:
    def __init__(self, config=None, params=None):
        self.params = params or ParameterStore()
        self.vehicle = FakeVehicle(self.params)
        self.ep = MavlinkEndpoint(self.vehicle, self.params, config or EndpointConfig(),
                                  unix_time=lambda: 1.7e9)
        self.ep.open_link("gcs", 0.0, GCS_PEER)
        self.ep.open_link("api", 0.0, API_PEER)
        self.gcs = Gcs(self.ep, "gcs", GCS_PEER)
        self.api = Gcs(self.ep, "api", API_PEER, sysid=245, compid=191)

    def run(self, t0, t1, dt=0.01, step_vehicle=True):
        """Tick the endpoint from t0 to t1 (injected time); returns all outgoing frames."""
        out = []
        n = int(round((t1 - t0) / dt))
        for k in range(n):
            if step_vehicle:
                self.vehicle.step(dt)
            out.extend(self.ep.tick(t0 + k * dt))
        return out


def acks(msgs, command=None):
    return [m for m in msgs if m.get_type() == "COMMAND_ACK"
            and (command is None or m.command == command)]


def of_type(msgs, t):
    return [m for m in msgs if m.get_type() == t]


@pytest.fixture
def world():
    return World()
