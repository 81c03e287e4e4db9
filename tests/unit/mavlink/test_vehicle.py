import math

import pytest

from autopilot.mavlink.vehicle import (
    FakeVehicle,
    Mode,
    Result,
    ThreadSafeVehicle,
    VehicleControl,
)
from autopilot.parameters import LearningStatus, ParameterStore, gain_name


def test_fake_satisfies_the_protocol():
    assert isinstance(FakeVehicle(), VehicleControl)
    assert isinstance(ThreadSafeVehicle(FakeVehicle()), VehicleControl)


def test_airspeed_follows_first_order_lag():
    v = FakeVehicle(tau_s=1.0)
    v0 = v.snapshot().airspeed_m_s
    assert v.set_airspeed_setpoint(25.0).accepted
    for _ in range(100):
        v.step(0.01)
    # V(tau) = V_sp + (V0 - V_sp) e^-1 (exact for the discretized exponential step)
    expect = 25.0 + (v0 - 25.0) * math.exp(-1.0)
    assert v.snapshot().airspeed_m_s == pytest.approx(expect, abs=1e-9)
    assert v.snapshot().tracking_error_m_s == pytest.approx(25.0 - expect, abs=1e-9)


@pytest.mark.parametrize("bad", [float("nan"), 14.9, 30.1, float("inf")])
def test_setpoint_outside_bounds_is_denied(bad):
    v = FakeVehicle(ParameterStore())
    o = v.set_airspeed_setpoint(bad)
    assert o.result is Result.DENIED and o.reason
    assert v.snapshot().airspeed_setpoint_m_s == pytest.approx(20.7264)


def test_learning_runs_through_phases_and_writes_the_gain():
    p = ParameterStore()
    v = FakeVehicle(p)
    assert v.start_learning().accepted
    s = v.snapshot()
    assert s.mode is Mode.AUTOTUNE and s.learning_episode == 1
    phases = []
    for _ in range(400):
        v.step(0.01)
        if not phases or phases[-1] is not v.snapshot().learning_phase:
            phases.append(v.snapshot().learning_phase)
    assert phases == [LearningStatus.WAITING_STEADY, LearningStatus.EXCITING,
                      LearningStatus.SOLVING, LearningStatus.APPLIED]
    s = v.snapshot()
    assert s.learned_gain_present and s.learning_progress == 1.0 and s.mode is Mode.GUIDED
    assert p.get("IRL_STATUS") == 4 and p.get("IRL_K_VALID") == 1
    assert p.get(gain_name(1, 6)) != 0.0


def test_stop_learning_returns_to_the_previous_mode():
    v = FakeVehicle()
    v.set_mode(Mode.MANUAL)
    v.start_learning()
    v.step(1.0)
    assert v.stop_learning().accepted
    assert v.snapshot().mode is Mode.MANUAL
    assert v.snapshot().learning_phase is LearningStatus.IDLE


def test_learning_without_plant_is_temporarily_rejected():
    v = FakeVehicle()
    v.set_plant_connected(False)
    assert v.start_learning().result is Result.TEMPORARILY_REJECTED
