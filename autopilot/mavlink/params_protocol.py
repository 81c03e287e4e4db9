"""The MAVLink parameter protocol over a ParameterStore (ArduPilot C-cast float encoding).

C-cast encoding: ``param_value`` is the value converted to float (an INT32 of 6 is sent as 6.0),
which is what an ArduPilot identity announces (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST) and
what pymavlink, MAVProxy, MAVSDK and QGC decode for ArduPilot. Every PARAM_SET is answered by a
PARAM_VALUE to all links, carrying the unchanged value when the set was refused.
"""

from __future__ import annotations

from autopilot.mavlink.codec import PARAM_ID_MAX_CHARS, mavlink, text_field
from autopilot.mavlink.context import Handler, HandlerContext, Request
from autopilot.parameters import ParameterStore, ParamType

_MAV_TYPE = {ParamType.INT32: mavlink.MAV_PARAM_TYPE_INT32,
             ParamType.REAL32: mavlink.MAV_PARAM_TYPE_REAL32}


def encode_value(value: float | int) -> float:
    """C-cast encoding: the numeric value as float, whatever the parameter's type (an INT32 of
    6 travels as 6.0; exact for |INT32| < 2**24, which every INT32 bound in the table is). The
    type travels beside the value, in ``param_type``; the bytewise encoding, which would need
    it here, is not offered (our identity is ArduPilot's)."""
    return float(value)


def decode_value(wire_value: float) -> float:
    """Inverse of :func:`encode_value`: the float as sent. Whether an INT32 parameter's value is
    an integer is the store's judgement (``ParameterStore.set`` refuses 6.5 and stores 6.0 as
    the int 6), so it is made once, for ground stations and the autopilot alike."""
    return float(wire_value)


def param_value(store: ParameterStore, name: str) -> mavlink.MAVLink_param_value_message:
    d = store.definition(name)
    return mavlink.MAVLink_param_value_message(
        name.encode("ascii"), encode_value(store.get(name)), _MAV_TYPE[d.type],
        len(store), store.index(name))


def handle_request_list(ctx: HandlerContext, req: Request, msg) -> None:
    for d in ctx.params.definitions:
        ctx.reply(req, param_value(ctx.params, d.name))


def handle_request_read(ctx: HandlerContext, req: Request, msg) -> None:
    if msg.param_index >= 0:
        name = ctx.params.name_at(msg.param_index)
    else:
        name = text_field(msg.param_id)[:PARAM_ID_MAX_CHARS]
    if name is not None and name in ctx.params:
        ctx.reply(req, param_value(ctx.params, name))


def handle_set(ctx: HandlerContext, req: Request, msg) -> None:
    name = text_field(msg.param_id)[:PARAM_ID_MAX_CHARS]
    if name not in ctx.params:
        ctx.statustext(mavlink.MAV_SEVERITY_WARNING, f"Unknown parameter {name}")
        return
    result = ctx.params.set(name, decode_value(msg.param_value))
    if not result.ok:
        ctx.statustext(mavlink.MAV_SEVERITY_WARNING, result.reason)
    ctx.queue_param_echo(name)  # echoed to all links, changed or not


HANDLERS: dict[str, Handler] = {
    "PARAM_REQUEST_LIST": handle_request_list,
    "PARAM_REQUEST_READ": handle_request_read,
    "PARAM_SET": handle_set,
}
