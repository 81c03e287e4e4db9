"""The MAVLink parameter protocol over a ParameterStore (ArduPilot C-cast float encoding).

C-cast encoding: ``param_value`` is the value converted to float (an INT32 of 6 is sent as 6.0),
which is what an ArduPilot identity announces (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST) and
what pymavlink, MAVProxy, MAVSDK and QGC decode for ArduPilot. Every PARAM_SET is answered by a
PARAM_VALUE to all links, carrying the unchanged value when the set was refused.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from autopilot.mavlink.codec import PARAM_ID_MAX_CHARS, mavlink, text_field
from autopilot.parameters import ParameterStore, ParamType

if TYPE_CHECKING:
    from autopilot.mavlink.endpoint import MavlinkEndpoint, Request

_MAV_TYPE = {ParamType.INT32: mavlink.MAV_PARAM_TYPE_INT32,
             ParamType.REAL32: mavlink.MAV_PARAM_TYPE_REAL32}


def encode_value(ptype: ParamType, value: float | int) -> float:
    """C-cast encoding: the numeric value as float (exact for |INT32| < 2**24)."""
    return float(value)


def decode_value(ptype: ParamType, wire_value: float) -> float:
    """Inverse of :func:`encode_value` (INT32 rounding happens in the store)."""
    return float(wire_value)


def param_value(store: ParameterStore, name: str) -> mavlink.MAVLink_param_value_message:
    d = store.definition(name)
    return mavlink.MAVLink_param_value_message(
        name.encode("ascii"), encode_value(d.type, store.get(name)), _MAV_TYPE[d.type],
        len(store), store.index(name))


def handle_request_list(ep: MavlinkEndpoint, req: Request, msg) -> None:
    for d in ep.params.definitions:
        ep.reply(req, param_value(ep.params, d.name))


def handle_request_read(ep: MavlinkEndpoint, req: Request, msg) -> None:
    if msg.param_index >= 0:
        name = ep.params.name_at(msg.param_index)
    else:
        name = text_field(msg.param_id)[:PARAM_ID_MAX_CHARS]
    if name is not None and name in ep.params:
        ep.reply(req, param_value(ep.params, name))


def handle_set(ep: MavlinkEndpoint, req: Request, msg) -> None:
    name = text_field(msg.param_id)[:PARAM_ID_MAX_CHARS]
    if name not in ep.params:
        ep.statustext(mavlink.MAV_SEVERITY_WARNING, f"Unknown parameter {name}")
        return
    d = ep.params.definition(name)
    result = ep.params.set(name, decode_value(d.type, msg.param_value))
    if not result.ok:
        ep.statustext(mavlink.MAV_SEVERITY_WARNING, result.reason)
    ep.queue_param_echo(name)  # echoed to all links, changed or not
