"""Key expressions: namespace, version chunk, vehicle validation."""

from __future__ import annotations

import pytest

from hfa_bus import ActuatorCommand, InvalidVehicleName, Keys, Sensors
from hfa_bus.keys import validate_vehicle
from hfa_bus.memory import key_matches
from hfa_bus.messages import all_specs


def test_keys_are_namespaced_by_vehicle_and_major_version():
    k = Keys("vfa1")
    assert k.sensors == "hfa/vfa1/@v1/sensors"
    assert k.actuator_cmd == "hfa/vfa1/@v1/actuator_cmd"
    assert k.plant_status == "hfa/vfa1/@v1/plant_status"
    assert k.ground_truth == "hfa/vfa1/@v1/ground_truth"
    assert k.sim_control == "hfa/vfa1/@v1/sim_control"
    assert k.autopilot_status == "hfa/vfa1/@v1/autopilot_status"
    assert k.alive_plant == "hfa/vfa1/@v1/alive/plant"
    assert k.alive_autopilot == "hfa/vfa1/@v1/alive/autopilot"


def test_topic_of_message_class_and_instance_agree():
    k = Keys("v")
    cmd = ActuatorCommand(step=0, time_ns=0, thrust_n=0.0, delta_ac_rad=0.0, delta_ao_rad=0.0,
                          delta_ec_rad=0.0, delta_eo_rad=0.0)
    assert k.topic(cmd) == k.topic(ActuatorCommand) == k.actuator_cmd
    assert k.topic(Sensors) == k.sensors
    assert len({k.topic(s.cls) for s in all_specs()}) == len(all_specs())


@pytest.mark.parametrize("name", ["", "A", "has/slash", "star*", "@v1", "-lead", "a b", "x$",
                                  "q?", "h#", "a" * 33, 7])
def test_invalid_vehicle_names_are_refused(name):
    with pytest.raises(InvalidVehicleName):
        Keys(name)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ["vfa1", "0", "hil_bench-2", "a" * 32])
def test_valid_vehicle_names_are_accepted(name):
    assert validate_vehicle(name) == name


def test_alive_wildcard_matches_both_roles_but_not_data_keys():
    k = Keys("vfa1")
    assert key_matches(k.alive_any, k.alive_plant)
    assert key_matches(k.alive_any, k.alive_autopilot)
    assert not key_matches(k.alive_any, k.sensors)


def test_wildcards_do_not_cross_the_verbatim_version_chunk():
    k = Keys("vfa1")
    assert key_matches("hfa/vfa1/@v1/*", k.sensors)
    assert not key_matches("hfa/vfa1/*/sensors", k.sensors)
    assert not key_matches("hfa/**", k.sensors)
    assert key_matches("hfa/*/@v1/**", k.alive_plant)
    assert not key_matches("hfa/*/@v2/**", k.alive_plant)


def test_key_matching_rules():
    assert key_matches("a/**/d", "a/d")
    assert key_matches("a/**/d", "a/b/c/d")
    assert not key_matches("a/*", "a/b/c")
    assert not key_matches("a/b", "a/b/c")
    with pytest.raises(ValueError):
        key_matches("a/$*", "a/b")
