"""Named presets (good defaults and the paper's settings) and the gain holder."""

import numpy as np
import pytest

from autopilot.learning import checks
from autopilot.learning.algorithm1 import learn_state_feedback
from autopilot.learning.augmented import lqr_pi
from autopilot.learning.presets import (
    ALGORITHM1,
    ALGORITHM2,
    PAPER_ALGORITHM1,
    PRESETS,
    LearningSettings,
    default_weights,
)
from autopilot.learning.results import GainHolder, LearningResult

from .episodes import algorithm1_data
from .vfa import system

Q, R = default_weights()


def test_presets_are_named_and_describe_their_windows():
    assert set(PRESETS) == {"algorithm1", "algorithm2", "sitl_algorithm1", "paper_algorithm1",
                            "paper_algorithm2"}
    assert ALGORITHM1.n_intervals == 200 and ALGORITHM1.window_s == pytest.approx(10.4)
    assert ALGORITHM2.n_intervals == 400 and ALGORITHM2.episode_s == pytest.approx(28.3)
    assert PAPER_ALGORITHM1.interval_s == pytest.approx(0.01)
    assert PAPER_ALGORITHM1.initial_gain == "zero"
    # highest excited frequency x sample step stays at 0.05 in the defaults
    assert max(ALGORITHM1.band_rad_s) * ALGORITHM1.sample_step_s <= 0.05


def test_a_preset_whose_interval_does_not_fit_its_rule_is_refused():
    with pytest.raises(ValueError, match="boole"):
        LearningSettings(name="bad", n_intervals=10, samples_per_interval=10,
                         sample_step_s=1e-3)


def test_papers_algorithm1_settings_are_unreliable_and_its_k0_is_rejected():
    # The paper's N = 200, dT = 0.01 s and eq. (38) excitation (1000 x 200 sines up to
    # 200 rad/s): with a stabilizing K0 the results are rejected or about 1e-3 off, where the
    # defaults on the same seeds are within 1e-6; the paper's K0 = 0 is rejected outright.
    s = system()
    K_lqr, _ = lqr_pi(s, Q, R)
    K0 = lqr_pi(s, Q, 100 * R)[0]
    for seed in range(5):
        paper = learn_state_feedback(algorithm1_data(s, K0, PAPER_ALGORITHM1, seed), Q, R, K0)
        good = learn_state_feedback(algorithm1_data(s, K0, ALGORITHM1, seed), Q, R, K0)
        assert good.accepted and np.linalg.norm(good.K - K_lqr) <= 1e-6 * np.linalg.norm(K_lqr)
        if paper.accepted:
            assert np.linalg.norm(paper.K - K_lqr) > 1e-4 * np.linalg.norm(K_lqr)
        else:
            assert paper.reason_code in (checks.K0_NOT_STABILIZING, checks.P_NOT_PSD,
                                         checks.NOT_CONVERGED, checks.RANK_DEFICIENT)
    data = algorithm1_data(s, K0, PAPER_ALGORITHM1, 0)
    zero = learn_state_feedback(data, Q, R, np.zeros((2, 7)))
    assert zero.reason_code == checks.K0_NOT_ADMISSIBLE


def _result(accepted, K):
    return LearningResult(accepted=accepted, reason=None if accepted else "x",
                          reason_code="" if accepted else "x", K=K, P=None, iterations=1,
                          converged=accepted)


def test_gain_holder_applies_only_accepted_finite_gains_of_the_right_shape():
    K0 = np.ones((2, 7))
    holder = GainHolder(K0)
    assert not holder.offer(_result(False, 2 * K0))
    assert not holder.offer(_result(True, np.full((2, 7), np.nan)))
    assert not holder.offer(_result(True, np.ones((2, 19))))
    assert not holder.offer(_result(True, None))
    np.testing.assert_array_equal(holder.K, K0)
    assert holder.offer(_result(True, 3 * K0))
    np.testing.assert_array_equal(holder.K, 3 * K0)
    assert len(holder.history) == 5


def test_gain_holder_hands_out_copies():
    holder = GainHolder(np.ones((2, 7)))
    holder.K[0, 0] = 99.0
    assert holder.K[0, 0] == 1.0
