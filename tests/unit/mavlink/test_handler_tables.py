"""The dispatch table: the handler modules' tables merged, no message name registered twice."""

import pytest

from autopilot.mavlink import commands, endpoint, params_protocol, services
from autopilot.mavlink.context import merge_handlers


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
