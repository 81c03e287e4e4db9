"""The link plan: which sockets an instance opens (defined once, used by server, demo, docs).

Instance N (default 0): system id N+1; UDP ports shifted by N, the TCP port by 10 N.

| link   | local UDP/TCP port | sends telemetry to | for                                 |
| ------ | ------------------ | ------------------ | ----------------------------------- |
| gcs    | UDP 18570 + N      | 14550 + N          | QGC, MAVProxy (PX4 SITL's GCS link) |
| api    | UDP 14580 + N      | 14540 + N          | MAVSDK (PX4 SITL's API link)        |
| gcs2   | UDP 18571 (N = 0)  | 14551 + N          | a second ground station             |
| tcp    | TCP 5760 + 10 N    | every client       | MAVProxy/QGC/pymavlink ``tcp:``     |

The gcs2 link's local port is only a preference: 18571 is instance 1's gcs port, so if it is
taken (and for every N > 0) gcs2 binds an ephemeral port. The local port of a push link does not
matter to ground stations: they listen on 14551 + N and answer to the source address.
Replies always go to the address the request came from; telemetry goes to the default address
and to every address that sent a valid frame recently.
"""

from __future__ import annotations

from dataclasses import dataclass

DEFAULT_HOST = "127.0.0.1"


@dataclass(frozen=True)
class UdpLink:
    name: str
    bind_port: int
    peer_port: int
    bind_optional: bool = False  # on EADDRINUSE fall back to an ephemeral port


@dataclass(frozen=True)
class LinkPlan:
    instance: int
    host: str
    udp: tuple[UdpLink, ...]
    tcp_port: int | None

    @property
    def system_id(self) -> int:
        return self.instance + 1

    @classmethod
    def for_instance(cls, instance: int = 0, host: str = DEFAULT_HOST,
                     tcp: bool = True) -> LinkPlan:
        if not 0 <= instance <= 253:
            raise ValueError("instance must be 0..253 (system id 1..254)")
        n = instance
        udp = (UdpLink("gcs", 18570 + n, 14550 + n), UdpLink("api", 14580 + n, 14540 + n),
               UdpLink("gcs2", 18571 if n == 0 else 0, 14551 + n, True))
        return cls(n, host, udp, 5760 + 10 * n if tcp else None)

    def describe(self) -> str:
        lines = [f"system id {self.system_id}"]
        for u in self.udp:
            local = u.bind_port or "(any)"
            lines.append(f"  {u.name:5s} udp {self.host}:{local} -> {self.host}:{u.peer_port}")
        if self.tcp_port is not None:
            lines.append(f"  tcp   listening on {self.host}:{self.tcp_port}")
        return "\n".join(lines)
