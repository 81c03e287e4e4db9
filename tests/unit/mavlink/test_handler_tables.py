"""The dispatch table: the handler modules' tables merged, no message name registered twice."""

import pytest

from autopilot.mavlink import commands, endpoint, params_protocol, services
from autopilot.mavlink.context import HandlerContext, merge_handlers


def _a(ctx, req, msg):
    pass


def _b(ctx, req, msg):
    pass


def test_the_endpoint_answers_exactly_the_union_of_the_handler_tables():
    tables = (commands.HANDLERS, params_protocol.HANDLERS, services.HANDLERS)
    assert endpoint.HANDLERS == {k: v for t in tables for k, v in t.items()}
    assert sum(map(len, tables)) == len(endpoint.HANDLERS)
    assert {"COMMAND_LONG", "COMMAND_INT", "PARAM_SET", "PING"} <= set(endpoint.HANDLERS)


def test_a_message_registered_twice_is_refused_with_both_handlers_named():
    with pytest.raises(ValueError, match="PING has two handlers: _a and _b"):
        merge_handlers({"PING": _a}, {"SET_MODE": _a}, {"PING": _b})


def test_merging_keeps_every_handler_of_disjoint_tables():
    assert merge_handlers({"PING": _a}, {}, {"SET_MODE": _b}) == {"PING": _a, "SET_MODE": _b}


def test_the_endpoint_provides_everything_the_handler_context_names(world):
    """No type checker runs here: the structural match of ``MavlinkEndpoint`` to the protocol
    the handlers are written against is checked by name."""
    names = set(HandlerContext.__annotations__) | {
        n for n in vars(HandlerContext) if not n.startswith("_")}
    assert {"vehicle", "params", "commands", "system_id", "reply", "ack"} <= names
    assert [n for n in sorted(names) if not hasattr(world.ep, n)] == []
    assert world.ep.system_id == world.ep.config.system_id
