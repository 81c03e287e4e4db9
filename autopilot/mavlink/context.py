"""What a MAVLink message handler is given: where the message came from and the endpoint's
services it may use.

The handler modules (``commands``, ``params_protocol``, ``services``) each export a table
``HANDLERS`` (message name -> :data:`Handler`); the endpoint merges them with
:func:`merge_handlers` and calls ``handler(ctx, request, msg)``. The handlers see the endpoint
only through :class:`HandlerContext`, so they depend on this module, never on the endpoint's:
the dispatching module imports the handlers, not the other way round.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Protocol

from autopilot.mavlink.codec import mavlink
from autopilot.mavlink.personality import Personality
from autopilot.mavlink.streams import StreamSchedule
from autopilot.mavlink.telemetry import TelemetryContext
from autopilot.mavlink.vehicle import VehicleControl, VehicleSnapshot
from autopilot.parameters import ParameterStore

Peer = tuple[str, int] | None
"""A UDP sender's (host, port); None on a stream link (one TCP client)."""


@dataclass(frozen=True)
class Request:
    """Where a message came from, so replies go back to exactly that place."""

    link: str
    peer: Peer
    src_system: int
    src_component: int
    now_s: float


class CommandRunner(Protocol):
    """The endpoint's command executor (``commands.CommandProcessor``): it keeps state across
    messages (the duplicate cache, the long-running learn), so it lives as long as the
    endpoint and the COMMAND_* handlers reach it through the context."""

    def handle(self, ctx: HandlerContext, req: Request, msg: mavlink.MAVLink_message) -> None:
        ...


class HandlerContext(Protocol):
    """Exactly what the handlers use of the endpoint (``MavlinkEndpoint`` provides it)."""

    vehicle: VehicleControl
    params: ParameterStore
    personality: Personality
    commands: CommandRunner

    @property
    def system_id(self) -> int:
        """Our MAVLink system id (AUTOPILOT_VERSION carries it)."""
        ...

    def snapshot(self, refresh: bool = False) -> VehicleSnapshot:
        """The vehicle's state of this step; ``refresh`` reads it again (after a change)."""
        ...

    def telemetry_context(self) -> TelemetryContext:
        """What the telemetry builders need to build a message now."""
        ...

    def schedule(self, name: str) -> StreamSchedule:
        """The stream schedule of link ``name`` (message intervals are per link)."""
        ...

    def reply(self, req: Request, msg: mavlink.MAVLink_message) -> None:
        """Send ``msg`` to the requester only."""
        ...

    def ack(self, req: Request, command: int, result: int, progress: int = 0) -> None:
        """COMMAND_ACK of ``command`` to the requester."""
        ...

    def statustext(self, severity: int, text: str) -> None:
        """STATUSTEXT to every link (rate-limited by the endpoint)."""
        ...

    def queue_param_echo(self, name: str) -> None:
        """PARAM_VALUE of ``name`` to every link, sent when the message is handled."""
        ...


Handler = Callable[[HandlerContext, Request, mavlink.MAVLink_message], None]
"""A message handler: ``handler(ctx, request, msg)``; answers through ``ctx``."""


def merge_handlers(*tables: Mapping[str, Handler]) -> dict[str, Handler]:
    """One dispatch table from the handler modules' tables. A message name in two tables is
    refused (ValueError): which handler answered would depend on the order of the merge."""
    merged: dict[str, Handler] = {}
    for table in tables:
        for name, handler in table.items():
            if name in merged:
                raise ValueError(f"MAVLink message {name} has two handlers: "
                                 f"{merged[name].__qualname__} and {handler.__qualname__}")
            merged[name] = handler
    return merged
