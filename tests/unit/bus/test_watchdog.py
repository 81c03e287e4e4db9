"""The real-time watchdog's clock: silence counted while the plant itself runs."""

from __future__ import annotations

import pytest

from hfa_bus.watchdog import OWN_PAUSE_S, CommandSilence

PERIOD_S = 0.01


def _looks(silence: CommandSilence, t0: float, n: int) -> float:
    """``n`` looks one period apart after ``t0``; the time of the last."""
    t = t0
    for _ in range(n):
        t += PERIOD_S
        assert not silence.look(t, PERIOD_S)
    return t


def test_silence_grows_by_the_periods_looked_at_and_ends_with_a_command():
    s = CommandSilence()
    s.look(0.0, PERIOD_S)
    t = _looks(s, 0.0, 25)
    assert s.silent_s == pytest.approx(0.25)
    s.commanded()
    assert s.silent_s == 0.0
    _looks(s, t, 3)
    assert s.silent_s == pytest.approx(0.03)


def test_the_plants_own_pause_counts_one_period_and_is_told():
    s = CommandSilence()
    s.look(0.0, PERIOD_S)
    t = _looks(s, 0.0, 5)
    assert s.look(t + 0.3, PERIOD_S)  # the machine stopped this process for 0.3 s
    assert s.silent_s == pytest.approx(0.06) and s.own_pauses == 1
    assert s.last_own_pause_s == pytest.approx(0.3)
    # A late look within the margin is no pause: it is silence.
    assert not s.look(t + 0.3 + PERIOD_S + 0.9 * OWN_PAUSE_S, PERIOD_S)
    assert s.silent_s == pytest.approx(0.06 + PERIOD_S + 0.9 * OWN_PAUSE_S)


def test_a_slow_plant_period_is_no_pause_and_a_paused_plant_owes_nothing():
    s = CommandSilence()
    s.look(0.0, 1.0)
    assert not s.look(1.0, 1.0)  # speed 0.01: one period per wall second
    assert s.silent_s == pytest.approx(1.0)
    s.commanded()
    assert not s.look(5.0, 1.0, publishing=False)  # paused 4 s: no sensors went out
    assert s.silent_s == 0.0 and s.own_pauses == 0
