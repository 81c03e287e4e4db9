import argparse
import io
import math
import struct

from gcs_tools import log, plot, tlog
from gcs_tools.protocol import mavlink

from .fakes import FakeLink, heartbeat, named, statustext, wire


def _hud(v):
    return wire(mavlink.MAVLink_vfr_hud_message(v, v, 0, 30, 100.0, 0.0))


def _frames():
    return [bytes(m.get_msgbuf()) for m in (heartbeat(), _hud(20.0), named("AS_SP", 22.0))]


def test_records_round_trip_time_and_frames():
    frames = _frames()
    data = b"".join(tlog.record(f, 1000.0 + 0.25 * k) for k, f in enumerate(frames))
    got = list(tlog.records(data))
    assert [f for _, f in got] == frames
    assert [t for t, _ in got] == [1000.0, 1000.25, 1000.5]
    msgs = tlog.read(data)
    assert [m.get_type() for _, m in msgs] == ["HEARTBEAT", "VFR_HUD", "NAMED_VALUE_FLOAT"]


def test_frame_lengths_of_v1_v2_and_signed_v2():
    assert tlog.frame_length(bytes([0xFE, 9, 0]), 0) == 17
    assert tlog.frame_length(bytes([0xFD, 9, 0]), 0) == 21
    assert tlog.frame_length(bytes([0xFD, 9, mavlink.MAVLINK_IFLAG_SIGNED]), 0) == 34
    assert tlog.frame_length(bytes([0x00, 9, 0]), 0) is None


def test_reading_stops_at_a_truncated_or_garbage_record():
    good = tlog.record(_frames()[0], 5.0)
    assert len(tlog.read(good + good[:-3])) == 1
    assert len(tlog.read(good + struct.pack(">Q", 1) + b"\x00garbage")) == 1


def test_corrupt_frame_is_skipped_not_fatal():
    frame = bytearray(_frames()[1])
    frame[-1] ^= 0xFF  # bad checksum
    data = tlog.record(bytes(frame), 1.0) + tlog.record(_frames()[2], 2.0)
    assert [m.get_type() for _, m in tlog.read(data)] == ["NAMED_VALUE_FLOAT"]


def test_log_writes_every_received_frame_with_a_readable_summary(tmp_path):
    link = FakeLink()
    for k in range(4):
        link.push(0.5 * k + 0.1, _hud(20.0 + k))
    path = tmp_path / "x.tlog"
    out = io.StringIO()
    assert log.run(link, argparse.Namespace(out=str(path), seconds=2.5), out) == 0
    msgs = tlog.read(path.read_bytes())
    assert [m.get_type() for _, m in msgs] == ["HEARTBEAT"] + ["VFR_HUD"] * 4
    assert [m.airspeed for _, m in msgs[1:]] == [20.0, 21.0, 22.0, 23.0]
    lines = out.getvalue().splitlines()
    assert lines[0] == f"wrote 5 messages in 2.5 s to {path}"
    assert lines[1].split() == ["VFR_HUD", "4", "(1.6/s)"]


def test_log_refuses_a_missing_directory_before_connecting(capsys, tmp_path):
    from .fakes import never_connect

    argv = ["--out", str(tmp_path / "no" / "x.tlog"), "--seconds", "1"]
    assert log.main(argv, connect=never_connect) == 2
    assert "does not exist" in capsys.readouterr().err


def test_intervals_hold_each_sample_until_the_next():
    s = plot.Series([0, 1, 2, 3, 4, 5], [0, 1, 1, 2, 4, 0])
    assert plot.intervals(s, lambda k: k in (1, 2, 3), 9.0) == [(1, 3, 1), (3, 4, 2)]
    assert plot.intervals(plot.Series([0, 1], [0, 2]), lambda k: k == 2, 9.0) == [(1, 9.0, 2)]


def _flight():
    """10 s: learning phases 1 (1..2 s), 2 (2..4 s), 3 (4..5 s), applied at 5 s."""
    recs = []
    for k in range(21):
        t = 0.5 * k
        phase = 0 if t < 1 else 1 if t < 2 else 2 if t < 4 else 3 if t < 5 else 4
        recs += [(100 + t, _hud(20 + 0.1 * k)), (100 + t, named("AS_SP", 22.0)),
                 (100 + t, named("LRN_PHASE", phase)), (100 + t, named("AS_ERR", 0.5))]
    recs.append((103.0, statustext("Learning: exciting", mavlink.MAV_SEVERITY_NOTICE)))
    return recs


def test_extract_sorts_series_and_finds_the_learning_run():
    d = plot.extract(_flight())
    assert d.duration_s == 10.0 and len(d.airspeed_m_s) == 21 and len(d.setpoint_m_s) == 21
    assert d.airspeed_m_s.v[-1] == 22.0 and d.events == [(3.0, "Learning: exciting")]
    assert plot.learning_intervals(d) == [(1.0, 2.0, 1), (2.0, 4.0, 2), (4.0, 5.0, 3)]
    assert plot.learning_runs(d) == 1
    assert plot.learning_results(d) == [(5.0, "applied")]


def test_without_lrn_phase_autotune_heartbeats_give_the_spans():
    recs = [(0.0, heartbeat(15)), (1.0, heartbeat(8)), (2.0, heartbeat(8)), (3.0, heartbeat(15))]
    d = plot.extract(recs)
    assert plot.learning_intervals(d) == [(1.0, 3.0, "AUTOTUNE")]


def test_servo_channels_that_move_are_the_surfaces():
    def servo(t, v):
        return (t, wire(mavlink.MAVLink_servo_output_raw_message(0, 0, v, 1500, *[0] * 6)))

    d = plot.extract([servo(0.0, 1400), servo(1.0, 1600)])
    assert set(d.servos_us) == {1, 2} and set(d.moving_servos()) == {1}


def test_render_writes_a_png_and_notes_missing_surfaces(tmp_path):
    out = tmp_path / "f.png"
    notes = plot.render(plot.extract(_flight()), str(out), "t")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert any("no control-surface data" in n for n in notes)


def test_plot_main_rejects_unreadable_input_with_exit_2(tmp_path, capsys):
    assert plot.main(["--tlog", str(tmp_path / "none.tlog"), "--out", "x.png"]) == 2
    assert plot.main(["--tlog", "a", "--out", str(tmp_path / "x.jpg")]) == 2
    assert capsys.readouterr().err.count("\n") == 2


def test_plot_main_on_a_log_without_messages_exits_1(tmp_path):
    p = tmp_path / "e.tlog"
    p.write_bytes(b"")
    assert plot.main(["--tlog", str(p), "--out", str(tmp_path / "e.png")]) == 1


def test_nan_values_are_not_plotted():
    s = plot.Series()
    s.add(0.0, math.nan)
    s.add(1.0, 2.0)
    assert (s.t, s.v) == ([1.0], [2.0])


def test_a_diverging_sample_does_not_flatten_the_plot():
    values = [20.0 + 0.01 * k for k in range(200)] + [-2e7]
    low, high, outside = plot.robust_limits(values)
    assert outside == 1
    assert 19.0 < low < 20.0 and 22.0 < high < 23.0  # percentiles 1/99 padded by >= 0.5


def test_well_behaved_data_keep_automatic_limits():
    assert plot.robust_limits([20.0 + 0.01 * k for k in range(200)]) is None
    assert plot.robust_limits([1.0, 1e9]) is None  # too few samples to judge
