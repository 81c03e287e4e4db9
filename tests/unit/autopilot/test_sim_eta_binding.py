"""SIM_ETA_DEG: a ground station's write reaches the plant, whatever the mirror does."""

import math
import threading

import pytest

from autopilot.outcome import Outcome
from autopilot.parameters import ParameterStore
from autopilot.sim_eta import CONFIRM_S, PARAM, SimEtaBinding


class Plant:
    def __init__(self, eta_deg: float) -> None:
        self.eta_rad: float | None = math.radians(eta_deg)
        self.requests: list[float] = []
        self.refuse = ""
        self.during_request = lambda: None  # what another thread does meanwhile

    def request(self, eta_rad: float) -> Outcome:
        self.during_request()
        if self.refuse:
            return Outcome.denied(self.refuse)
        self.requests.append(math.degrees(eta_rad))
        return Outcome.ok()


def bound(eta_deg: float):
    params, plant, said = ParameterStore(), Plant(eta_deg), []
    binding = SimEtaBinding(params, plant.request, lambda: plant.eta_rad, said.append)
    params.add_listener(binding.on_param_change)
    binding.tick(0.0)
    assert params.get(PARAM) == eta_deg
    return params, plant, binding, said


def test_a_ground_station_write_during_a_mirror_write_on_another_thread_is_requested():
    # The CI failure of stop 18: the mirror's "this is my own write" flag was shared by
    # the service thread and the MAVLink thread; a PARAM_SET handled while the mirror was
    # writing was taken for the mirror's echo and the plant never moved.
    params, plant, binding, _ = bound(10.0)
    inside, release = threading.Event(), threading.Event()
    mirror_thread: list[threading.Thread] = []

    def slow_listener(name, value):  # holds the mirror inside its write
        if threading.current_thread() in mirror_thread:
            inside.set()
            assert release.wait(5.0)

    params.add_listener(slow_listener)
    plant.eta_rad = math.radians(10.5)  # a new report: the mirror writes it
    t = threading.Thread(target=binding.tick, args=(1.0,))
    mirror_thread.append(t)
    t.start()
    try:
        assert inside.wait(5.0)
        assert params.set(PARAM, 11.0).ok  # the ground station, meanwhile
    finally:
        release.set()
        t.join(5.0)
    assert plant.requests == pytest.approx([11.0])
    assert params.get(PARAM) == 11.0


def test_a_fresh_write_is_not_reverted_before_the_plant_answers_and_then_shows_its_answer():
    params, plant, binding, said = bound(10.0)
    assert params.set(PARAM, 11.0).ok
    for t in (1.0, 2.0, 3.0):  # the plant still reports 10 deg: the write stands
        binding.tick(t)
        assert params.get(PARAM) == 11.0
    plant.eta_rad = math.radians(11.0)
    binding.tick(4.0)
    assert params.get(PARAM) == 11.0 and not said
    plant.eta_rad = math.radians(12.0)  # moved by something else (a reset): shown
    binding.tick(5.0)
    assert params.get(PARAM) == 12.0


def test_an_unconfirmed_move_is_said_and_the_parameter_shows_the_plant_again():
    params, plant, binding, said = bound(10.0)
    assert params.set(PARAM, 11.0).ok
    binding.tick(100.0)  # the deadline starts at the first tick after the request
    binding.tick(100.0 + CONFIRM_S - 0.1)
    assert params.get(PARAM) == 11.0 and not said
    binding.tick(100.0 + CONFIRM_S)
    assert params.get(PARAM) == 10.0
    assert len(said) == 1 and "not confirmed" in said[0]
    assert plant.requests == pytest.approx([11.0])  # the mirror's write asked nothing


def test_a_refused_move_puts_the_plants_trim_back_at_once():
    params, plant, binding, said = bound(10.0)
    plant.refuse = "learning: move the trim after it"
    assert params.set(PARAM, 11.0).ok  # the store takes it; the binding puts it back
    assert params.get(PARAM) == 10.0
    assert plant.requests == []
    binding.tick(1.0)
    assert params.get(PARAM) == 10.0 and not said


def test_a_move_refused_before_any_plant_report_puts_the_previous_value_back():
    params, plant = ParameterStore(), Plant(10.0)
    plant.eta_rad = None  # no PlantStatus yet
    plant.refuse = "no plant"
    binding = SimEtaBinding(params, plant.request, lambda: plant.eta_rad)
    params.add_listener(binding.on_param_change)
    before = params.get(PARAM)
    assert params.set(PARAM, 12.0).ok
    assert params.get(PARAM) == before and plant.requests == []
    plant.refuse = ""
    assert params.set(PARAM, 12.0).ok  # accepted: it stands until the plant answers
    binding.tick(0.0)
    assert params.get(PARAM) == 12.0 and plant.requests == pytest.approx([12.0])


def test_the_answer_to_an_earlier_move_shown_during_a_new_request_does_not_revert_it():
    # The CI failure of stop 19's first run: 6 then 7 deg in quick succession; the plant's
    # status for 6 reached the service thread while the request for 7 was being sent, was
    # shown (nothing was pending yet), and the parameter read 6 until the plant said 7.
    params, plant, binding, _ = bound(5.0)
    assert params.set(PARAM, 6.0).ok  # the plant's answer has not come yet

    def service_thread_meanwhile():
        plant.eta_rad = math.radians(6.0)
        binding.tick(1.0)

    plant.during_request = service_thread_meanwhile
    assert params.set(PARAM, 7.0).ok
    assert params.get(PARAM) == 7.0
    plant.during_request = lambda: None
    binding.tick(2.0)  # the plant still says 6: the write stands
    assert params.get(PARAM) == 7.0
    plant.eta_rad = math.radians(7.0)
    binding.tick(3.0)
    assert params.get(PARAM) == 7.0 and plant.requests == pytest.approx([6.0, 7.0])


def test_a_report_shown_between_the_stores_write_and_its_listener_does_not_overwrite_it():
    # The window left at stop 19: the store takes a ground station's value, then calls its
    # listeners; a new plant report shown in between (the ramp's end, 5.995 -> 6.000 deg)
    # overwrote the fresh write, and the parameter read the old trim until the plant
    # confirmed the new one. The mirror now compares and sets under the store's lock.
    params, plant = ParameterStore(), Plant(5.995)
    binding = SimEtaBinding(params, plant.request, lambda: plant.eta_rad)

    def service_thread_meanwhile(name, value):  # runs before the binding's listener
        if name == PARAM and value == 7.0:
            plant.eta_rad = math.radians(6.0)
            binding.tick(1.0)
            assert params.get(PARAM) == 7.0  # not overwritten by the report

    params.add_listener(service_thread_meanwhile)
    params.add_listener(binding.on_param_change)
    binding.tick(0.0)
    assert params.get(PARAM) == 5.995
    assert params.set(PARAM, 7.0).ok
    assert params.get(PARAM) == 7.0 and plant.requests == pytest.approx([7.0])
    binding.tick(2.0)  # the plant still says 6: the write stands
    assert params.get(PARAM) == 7.0
    plant.eta_rad = math.radians(7.0)
    binding.tick(3.0)
    assert params.get(PARAM) == 7.0
    plant.eta_rad = math.radians(8.0)  # moved by something else: shown
    binding.tick(4.0)
    assert params.get(PARAM) == 8.0


def test_compare_and_set_refuses_a_value_changed_meanwhile_and_keeps_the_store():
    params = ParameterStore()
    assert params.set(PARAM, 4.0).ok
    r = params.set_internal_if(PARAM, 9.0, expected=3.0)
    assert not r.ok and "changed meanwhile" in r.reason and params.get(PARAM) == 4.0
    assert params.set_internal_if(PARAM, 9.0, expected=4.0).ok and params.get(PARAM) == 9.0
    assert not params.set_internal_if("NO_SUCH", 1.0, expected=0.0).ok
    assert not params.set_internal_if(PARAM, math.nan, expected=9.0).ok
    assert params.get(PARAM) == 9.0
