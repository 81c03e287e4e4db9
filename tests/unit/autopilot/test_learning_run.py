"""A learning run's life on its own: stages, the verdict once, every early end the same way."""

import dataclasses

import numpy as np
import pytest

from autopilot import methods
from autopilot.gains import GAIN_LEARNED, GainBook
from autopilot.learning.results import LearningResult
from autopilot.learning_run import LearningRun
from autopilot.methods import SolveJob
from autopilot.modes import ModeMachine
from autopilot.settings import ControlSettings
from hfa_bus import AutopilotMode, LearningPhase

NUMBER = 41


class _Episode:
    def __init__(self, seed):
        self.phase, self.result, self.reason, self.progress = LearningPhase.EXCITATION, None, "", 0
        self.settings = dataclasses.make_dataclass("S", ["seed", "window_s"])(seed, 1.0)

    def data(self):
        return "data"

    def finish(self, result):
        self.result = result
        self.phase = LearningPhase.APPLIED if result.accepted else LearningPhase.REJECTED

    def abort(self, reason):
        self.phase, self.reason = LearningPhase.REJECTED, reason


class _Method:
    name, fail = "fake", None

    def refusal(self, s):
        return None

    def begin(self, s, h, seed, t_s):
        if self.fail == "begin":
            raise RuntimeError("boom")
        return _Episode(seed), "fake, {stage}"

    def record(self, ep, m, burst, zs, last):
        if self.fail == "record":
            raise RuntimeError("boom")
        ep.phase = LearningPhase.SOLVING

    def exploration(self, ep, m):
        return np.array([np.nan, 0.0]) if self.fail == "exploration" else np.zeros(2)

    def job(self, ep, s, K, z_sources):
        return SolveJob(lambda *a: None, ep.data(), np.eye(8), np.eye(2), K)


FAKE = _Method()


@pytest.fixture(autouse=True, scope="module")
def _registered():
    methods.register(NUMBER, FAKE)
    yield
    methods.unregister(NUMBER)


def _run(refine=0):
    FAKE.fail = None
    s = ControlSettings(method=NUMBER, refine_stages=refine, settle_s=2.0)
    modes = ModeMachine()
    modes.sensors_ok()
    events = []
    run = LearningRun(s, GainBook(s), modes, events)
    assert modes.request_learning(True).accepted
    assert run.start(0.01, 10.0) is None
    return run, modes, events


def _accepted(K, worse=False):
    P = [np.eye(8), np.eye(8) * (2.0 if worse else 0.5)]
    return LearningResult(True, None, "", K, P[-1], 1, True, (K, K), tuple(P))


def test_an_accepted_stage_schedules_the_next_and_a_rejected_refinement_keeps_it():
    run, modes, events = _run(refine=1)
    assert events[-1] == "learning started (fake, stage 1/2)"
    run.record(None, None, None, None)  # the fake's data are complete
    assert run.pending_job(run.gains.K0, None) is not None and run.takes_result()
    K = np.full((2, 8), 0.1)
    assert run.finish(run.judge(_accepted(K)), 10.0)
    assert modes.mode is AutopilotMode.LEARNING and run.progress == pytest.approx(0.5)
    assert not run.maybe_next_stage(0.01, 11.9)  # settle_s after the result
    assert run.maybe_next_stage(0.01, 12.0)
    assert events[-1] == "refinement started (fake, stage 2/2)"
    assert not run.finish(run.judge(_accepted(2 * K, worse=True)), 13.0)
    assert events[-1].startswith("refinement rejected: data say the new gain is no better")
    assert modes.mode is AutopilotMode.HOLD_LEARNED and run.applied
    np.testing.assert_array_equal(run.gains.holder.K, K)
    assert run.gains.source == GAIN_LEARNED


def test_a_verdict_is_judged_once():
    run, _, _ = _run()
    result = _accepted(np.full((2, 8), 0.1))
    verdict = run.judge(result)
    assert run.judge(verdict) is verdict


@pytest.mark.parametrize("how", ["stop", "excursion", "solver"])
def test_every_early_end_aborts_the_episode_stops_k0_and_restores_the_mode(how):
    run, modes, events = _run(refine=1)
    run.gains.fly_k0(True)
    run.abort(f"{how} reason", f"learning rejected: {how} reason")
    assert run.episode.phase is LearningPhase.REJECTED and run.episode.reason == f"{how} reason"
    assert modes.mode is AutopilotMode.HOLD and not run.learning
    np.testing.assert_array_equal(run.gains.in_use(AutopilotMode.LEARNING), run.gains.holder.K)
    assert not run.maybe_next_stage(0.01, 1e9) and events[-1].endswith(f"{how} reason")


@pytest.mark.parametrize("where", ["record", "exploration"])
def test_a_method_that_fails_ends_its_run_with_the_reason(where):
    run, modes, events = _run()
    FAKE.fail = where
    if where == "record":
        run.record(None, None, None, None)
    else:
        assert run.exploration(None) is None
    assert modes.mode is AutopilotMode.HOLD
    assert events[-1].startswith(f"learning rejected: learning method failed ({where})")


def test_a_method_that_cannot_begin_is_refused():
    s = ControlSettings(method=NUMBER)
    modes = ModeMachine()
    modes.sensors_ok()
    run = LearningRun(s, GainBook(s), modes, [])
    FAKE.fail = "begin"
    assert modes.request_learning(True).accepted
    why = run.start(0.01, 0.0)
    assert why == "learning method failed to begin: RuntimeError: boom"
    assert modes.mode is AutopilotMode.HOLD
    FAKE.fail = None


def test_an_unregistered_method_is_refused_with_a_reason():
    s = ControlSettings(method=99)
    run = LearningRun(s, GainBook(s), ModeMachine(), [])
    assert run.refusal() == "IRL_METHOD 99 is no registered learning method"
