"""Chunked STATUSTEXT: what the autopilot splits, the ground tools join back whole."""

from types import SimpleNamespace

import pytest

from autopilot.mavlink import telemetry
from gcs_tools.link import Link
from gcs_tools.plot import extract
from gcs_tools.statustext import CHUNK_WAIT_S, GAP, MAX_OPEN, TextAssembler
from tests.unit.gcs.fakes import heartbeat, mavlink, statustext, wire

REASON = ("learning rejected: the data show K0 is not stabilizing (the window's even and "
          "odd intervals disagree by 12 %)")


def chunks(text: str, text_id: int = 7, severity: int = mavlink.MAV_SEVERITY_WARNING):
    return [wire(m) for m in telemetry.statustexts(severity, text, text_id)]


@pytest.mark.parametrize("n", [1, 49, 50, 51, 99, 100, 101, 150, 249, 250])
def test_every_length_the_autopilot_sends_is_joined_back_whole(n):
    text = "".join(chr(ord("A") + i % 26) for i in range(n))
    a = TextAssembler()
    out = [m for c in chunks(text) for m in a.feed(c, 0.0)]
    assert [m.text for m in out] == [text]
    assert out[0].severity == mavlink.MAV_SEVERITY_WARNING
    assert a.flush() == []


def test_interleaved_texts_and_other_messages_pass_in_order():
    a, hb = TextAssembler(), heartbeat()
    first, second = chunks(REASON, 1), chunks("x" * 60, 2)
    fed = [first[0], second[0], hb, first[1], statustext("short"), second[1], first[2]]
    out = [m for msg in fed for m in a.feed(msg, 0.0)]
    assert [m.get_type() if m.get_type() != "STATUSTEXT" else m.text for m in out] == [
        "HEARTBEAT", "short", "x" * 60, REASON]


def test_a_text_whose_chunks_stop_coming_is_given_as_far_as_it_got():
    a = TextAssembler()
    c = chunks(REASON, 3)
    assert a.feed(c[0], 0.0) == [] and a.feed(c[2], 0.1) == []  # chunk 1 lost
    hb = heartbeat()
    assert a.feed(hb, CHUNK_WAIT_S - 0.01) == [hb]
    out = a.feed(hb, CHUNK_WAIT_S)
    assert [m.text for m in out[:-1]] == [REASON[:50] + GAP + REASON[100:]] and out[-1] is hb
    a.feed(chunks(REASON, 4)[0], 10.0)  # the end of a log: what is open, marked unfinished
    assert [m.text for m in a.flush()] == [REASON[:50] + GAP]


def test_at_most_max_open_texts_are_held():
    a = TextAssembler()
    out = [m for i in range(MAX_OPEN + 3) for m in a.feed(chunks(REASON, i + 1)[0], i * 0.01)]
    assert [m.text for m in out] == [REASON[:50] + GAP] * 3
    assert len(a.flush()) == MAX_OPEN


class _Conn:
    """Just enough of a pymavlink connection for Link.recv."""

    def __init__(self, msgs):
        self.msgs = list(msgs)
        self.mav = SimpleNamespace(srcSystem=255, srcComponent=190, send=lambda m: None)

    def recv_match(self, blocking, timeout):
        return self.msgs.pop(0) if self.msgs else None


def test_the_link_gives_a_chunked_text_as_one_message(monkeypatch):
    monkeypatch.setattr("gcs_tools.link._send_gcs_heartbeat", lambda conn: None)
    c = chunks(REASON, 9)
    t = iter(range(10_000))
    link = Link(_Conn([c[0], heartbeat(), c[1], c[2], statustext("after")]), heartbeat(),
                clock=lambda: next(t) * 0.001)
    got = [link.recv(1.0) for _ in range(3)]
    assert [m.get_type() for m in got] == ["HEARTBEAT", "STATUSTEXT", "STATUSTEXT"]
    assert [m.text for m in got[1:]] == [REASON, "after"]
    assert link.recv(0.01) is None


def test_a_tlog_shows_a_chunked_text_as_one_event():
    recs = [(100.0, heartbeat()), *((100.5, m) for m in chunks(REASON, 5)),
            (101.0, statustext("done"))]
    d = extract(recs)
    assert d.events == [(0.5, REASON), (1.0, "done")]
