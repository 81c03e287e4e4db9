import argparse
import io

from gcs_tools import learn
from gcs_tools.protocol import CMD_LEARN, GAIN_PARAMS, mavlink

from .fakes import FakeLink, ack, heartbeat, named, param_value, statustext

IN_PROGRESS = mavlink.MAV_RESULT_IN_PROGRESS
AUTOTUNE = mavlink.MAV_CMD_DO_AUTOTUNE_ENABLE


def _tracker(command=CMD_LEARN):
    return learn.LearnTracker(command, 255, 190, 0.0)


def test_progress_follows_in_progress_acks_and_final_accept_completes():
    t = _tracker()
    t.feed(ack(CMD_LEARN, IN_PROGRESS, 16), 0.5)
    t.feed(ack(CMD_LEARN, IN_PROGRESS, 255), 0.7)  # 255: progress unknown, kept at 16
    assert (t.progress_pct, t.done) == (16.0, False)
    t.feed(ack(CMD_LEARN, IN_PROGRESS, 66), 1.0)
    t.feed(ack(CMD_LEARN, mavlink.MAV_RESULT_ACCEPTED, 100), 3.0)
    assert t.done and t.success and t.progress_pct == 100.0
    assert t.outcome_text() == "ACCEPTED"


def test_final_failed_ack_reports_the_last_warning_text():
    t = _tracker()
    assert t.feed(statustext("gain rejected: data rank deficient"), 2.0) == [
        "gain rejected: data rank deficient"]
    t.feed(ack(CMD_LEARN, mavlink.MAV_RESULT_FAILED), 2.1)
    assert t.done and t.success is False
    assert t.outcome_text() == "FAILED: gain rejected: data rank deficient"


def test_acks_for_other_commands_or_requesters_are_ignored():
    t = _tracker()
    t.feed(ack(mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_RESULT_ACCEPTED), 1.0)
    t.feed(ack(CMD_LEARN, mavlink.MAV_RESULT_ACCEPTED, target=(200, 190)), 1.0)
    assert not t.done


def test_silent_acks_while_running_ask_for_status_and_rejected_status_fails():
    t = _tracker()
    t.feed(ack(CMD_LEARN, IN_PROGRESS, 10), 1.0)
    assert not t.ack_silent(3.9) and t.ack_silent(4.1)
    t.apply_status(1)  # still waiting: not done
    assert not t.done
    t.apply_status(5)
    assert t.done and t.success is False and "rejected" in t.reason


def test_autotune_run_ends_on_lrn_phase_after_an_active_phase():
    t = _tracker(None)
    t.feed(named("LRN_PHASE", 4.0), 0.1)  # a previous run's result: not our end
    assert not t.done
    t.feed(named("LRN_PHASE", 2.0), 0.6)
    t.feed(named("LRN_PROG", 0.5), 0.6)
    assert t.progress_pct == 50.0 and t.phase == 2
    t.feed(named("LRN_PHASE", 4.0), 3.0)
    assert t.done and t.success


def test_autotune_run_leaving_the_mode_is_done_with_unknown_outcome():
    t = _tracker(None)
    t.feed(heartbeat(custom_mode=8), 0.5)
    t.feed(heartbeat(custom_mode=15), 3.5)
    assert t.done and t.success is None


def test_bar_is_fixed_width_and_clamped():
    assert learn.format_bar(50, 2, 1.5, width=10) == "[#####-----]  50%  exciting          1.5 s"
    assert learn.format_bar(250, None, 0, width=4).startswith("[####] 100%  -")
    assert learn.format_bar(float("nan"), None, 0, width=4).startswith("[----]   0%")


def test_gain_matrix_is_2_by_8_in_row_major_parameter_order():
    values = {name: float(i) for i, name in enumerate(GAIN_PARAMS)}
    k = learn.gain_matrix(values)
    assert k[0] == list(range(8)) and k[1] == list(range(8, 16))
    del values["IRL_K1_7"]
    assert learn.gain_matrix(values) is None


def test_matrix_and_diagnostics_formatting():
    lines = learn.format_matrix([[0.01] * 7, [-2.5e-5] * 7])
    assert lines[0].split() == ["V", "alpha", "h", "theta", "q", "eta", "eta_dot", "e_I"]
    assert lines[1].split() == ["delta_ao"] + ["0.01"] * 7
    assert lines[2].split() == ["delta_ec"] + ["-2.5e-05"] * 7
    text = learn.format_diagnostics({"IRL_STATUS": 4, "IRL_ITERS": 6, "IRL_ERR": 1.4e-8})
    assert text == "IRL_STATUS 4 (applied)  IRL_ITERS 6  IRL_ERR 1.4e-08"
    assert "no learning diagnostics" in learn.format_diagnostics({})


# --- the command loop against a scripted vehicle --------------------------------------------
class ScriptedLearner:
    """Answers USER_1 with IN_PROGRESS every 0.5 s then a final ack; serves parameters."""

    def __init__(self, final=mavlink.MAV_RESULT_ACCEPTED, lose_final=False, steps=4):
        self.final, self.lose_final, self.steps = final, lose_final, steps
        self.params = {name: 0.1 * (i + 1) for i, name in enumerate(GAIN_PARAMS)}
        self.params.update({"IRL_STATUS": 4 if final == mavlink.MAV_RESULT_ACCEPTED else 5,
                            "IRL_ITERS": 6, "IRL_ERR": 1e-9})

    def __call__(self, msg, link):
        kind = msg.get_type()
        if kind == "COMMAND_LONG" and msg.command == CMD_LEARN:
            out = [(0.0, ack(CMD_LEARN, IN_PROGRESS, 0))]
            out += [(0.5 * k, ack(CMD_LEARN, IN_PROGRESS, min(99, 25 * k)))
                    for k in range(1, self.steps)]
            if self.final == mavlink.MAV_RESULT_FAILED:
                out.append((0.5 * self.steps - 0.01, statustext("gain rejected: unstable")))
            if not self.lose_final:
                out.append((0.5 * self.steps, ack(CMD_LEARN, self.final, 100)))
            return out
        if kind == "COMMAND_LONG" and msg.command == AUTOTUNE:
            return [(0.0, ack(AUTOTUNE, mavlink.MAV_RESULT_ACCEPTED))]
        if kind == "PARAM_REQUEST_READ":
            name = msg.param_id
            if name in self.params:
                return [(0.001, param_value(name, self.params[name]))]
        return []


def _args(**kw):
    base = dict(timeout=60.0, autotune=False, ack_timeout=1.0)
    base.update(kw)
    return argparse.Namespace(**base)


def test_learn_run_prints_texts_bar_and_matrix_and_exits_0():
    out = io.StringIO()
    link = FakeLink(ScriptedLearner())
    assert learn.run(link, _args(), out) == 0
    text = out.getvalue()
    assert "learning finished: ACCEPTED" in text and "] 100%" in text
    assert "delta_ao" in text and "IRL_STATUS 4 (applied)" in text
    row = next(line for line in text.splitlines() if line.startswith("delta_ec"))
    assert [float(v) for v in row.split()[1:]] == [round(0.1 * k, 10) for k in range(9, 17)]


def test_learn_final_failed_exits_1_with_reason(capsys):
    out = io.StringIO()
    assert learn.run(FakeLink(ScriptedLearner(mavlink.MAV_RESULT_FAILED)), _args(), out) == 1
    assert "FAILED: gain rejected: unstable" in capsys.readouterr().err


def test_lost_final_ack_is_recovered_from_irl_status():
    out = io.StringIO()
    link = FakeLink(ScriptedLearner(lose_final=True))
    assert learn.run(link, _args(), out) == 0
    assert "final ack missing; IRL_STATUS = 4" in out.getvalue()


def test_timeout_stops_learning_and_exits_1(capsys):
    link = FakeLink(ScriptedLearner(lose_final=True, steps=400))
    assert learn.run(link, _args(timeout=2.0), io.StringIO()) == 1
    stops = [m for m in link.sent_of("COMMAND_LONG") if m.command == AUTOTUNE]
    assert stops and stops[0].param1 == 0.0
    assert "no result within 2 s" in capsys.readouterr().err


def test_refused_start_exits_1(capsys):
    link = FakeLink(lambda m, lk: [(0.0, ack(m.command, mavlink.MAV_RESULT_UNSUPPORTED))])
    assert learn.run(link, _args(), io.StringIO()) == 1
    assert "learning not started: UNSUPPORTED" in capsys.readouterr().err


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_tty_bar_is_redrawn_in_place_only_when_it_changes():
    s = _Tty()
    d = learn.ProgressDisplay(s, True)
    t = _tracker()
    d.bar(t, 0.0)
    d.bar(t, 0.01)  # same text: not redrawn
    d.text("Learning: solving")
    t.progress_pct = 50
    d.bar(t, 0.5)
    d.end()
    frames = s.getvalue().split("\r\x1b[K")
    assert len(frames) == 4 and frames[0] == "" and frames[1].startswith("[---")
    assert frames[2] == "  Learning: solving\n"
    assert frames[3].startswith("[###############---") and frames[3].endswith("0.5 s\n")


class SettlingLearner(ScriptedLearner):
    """Refuses USER_1 with "not steady" the first ``refusals`` times, then learns."""

    def __init__(self, refusals: int):
        super().__init__()
        self.refusals = refusals

    def __call__(self, msg, link):
        if (msg.get_type() == "COMMAND_LONG" and msg.command == CMD_LEARN
                and self.refusals > 0):
            self.refusals -= 1
            return [(0.0, ack(CMD_LEARN, mavlink.MAV_RESULT_DENIED)),
                    (0.001, statustext("Learning: not steady: steady 4.0 of 10 s"))]
        return super().__call__(msg, link)


def test_learn_waits_while_the_vehicle_is_not_steady_and_then_runs():
    out = io.StringIO()
    vehicle = SettlingLearner(refusals=3)
    assert learn.run(FakeLink(vehicle), _args(), out) == 0
    text = out.getvalue()
    assert vehicle.refusals == 0 and "waiting for steady flight" in text
    assert "learning finished: ACCEPTED" in text  # the refusals' acks are not the result


def test_learn_gives_up_on_a_vehicle_that_never_settles_within_the_timeout(capsys):
    out = io.StringIO()
    assert learn.run(FakeLink(SettlingLearner(refusals=1000)), _args(timeout=9.0), out) == 1
    assert "not steady" in capsys.readouterr().err
