"""The gain book: start gains, the flown gain by mode, and the one rule for applying results."""

import dataclasses

import numpy as np

from autopilot.gains import (
    GAIN_FACTORY,
    GAIN_K0,
    GAIN_LEARNED,
    GainBook,
    initial_gain,
    judge,
    start_gain,
)
from autopilot.learning.results import LearningResult
from autopilot.settings import ControlSettings
from hfa_bus import AutopilotMode


def _result(K, P_first=2.0, P_last=1.0, accepted=True):
    return LearningResult(accepted=accepted, reason=None if accepted else "no", reason_code="",
                          K=K, P=np.eye(8) * P_last, iterations=1, converged=True,
                          K_history=(K, K), P_history=(np.eye(8) * P_first, np.eye(8) * P_last))


def test_start_gains_factory_k0_and_learned():
    s = ControlSettings()
    K0 = initial_gain(s)
    assert K0.shape == (2, 8) and np.all(K0[:, -1] == s.k0_integral) and K0[1, 2] == 5e-4
    assert start_gain(s)[1] == GAIN_K0
    factory = np.full((2, 8), 0.1)
    assert start_gain(dataclasses.replace(s, factory_K=factory))[1] == GAIN_FACTORY
    book = GainBook(s, learned_K=np.ones((2, 8)))
    assert book.source == GAIN_LEARNED and book.learned
    assert GainBook(s, learned_K=np.ones((2, 7))).source == GAIN_K0  # wrong size: not used


def test_the_flown_gain_by_mode():
    baseline = np.full((2, 8), 3.0)
    book = GainBook(ControlSettings(baseline_K=baseline))
    np.testing.assert_array_equal(book.in_use(AutopilotMode.BASELINE), baseline)
    book.fly_k0(True)
    np.testing.assert_array_equal(book.in_use(AutopilotMode.LEARNING), book.K0)
    np.testing.assert_array_equal(book.in_use(AutopilotMode.HOLD), book.holder.K)
    book.fly_k0(False)
    np.testing.assert_array_equal(book.in_use(AutopilotMode.LEARNING), book.holder.K)


def test_judge_rejects_a_result_its_own_values_call_worse_and_a_malformed_gain():
    K = np.full((2, 8), 0.2)
    assert judge(_result(K), (2, 8)).accepted
    worse = judge(_result(K, P_first=1.0, P_last=2.0), (2, 8))
    assert not worse.accepted and worse.reason_code == "not_better"
    for bad in (np.full((2, 7), 0.2), np.full((2, 8), np.nan), None):
        v = judge(_result(bad), (2, 8))
        assert not v.accepted and v.reason_code == "bad_gain" and "2 x 8" in v.reason
    rejected = _result(K, accepted=False)
    assert judge(rejected, (2, 8)) is rejected


def test_offer_applies_only_a_judged_acceptance_and_ends_the_k0_episode():
    book = GainBook(ControlSettings())
    book.fly_k0(True)
    K = np.full((2, 8), 0.2)
    assert not book.offer(judge(_result(K, accepted=False), (2, 8)))
    assert book.source == GAIN_K0 and book.updates == 0
    np.testing.assert_array_equal(book.in_use(AutopilotMode.LEARNING), book.holder.K)
    assert book.offer(judge(_result(K), (2, 8)))
    assert book.source == GAIN_LEARNED and book.updates == 1
    np.testing.assert_array_equal(book.holder.K, K)
    book.reconfigure(ControlSettings(factory_K=np.ones((2, 8))))
    np.testing.assert_array_equal(book.holder.K, K)  # a learned gain survives new settings
