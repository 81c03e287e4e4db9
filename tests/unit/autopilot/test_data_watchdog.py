"""The service's data watchdog (FAILSAFE after ``data_timeout_s`` without usable sensors)
and the first sample: a sample stepped while the watchdog waits for the lock is seen."""

from __future__ import annotations

import math
import threading
import time

from autopilot.baseline import load_design_model, with_model
from autopilot.core import AutopilotCore
from autopilot.parameters import ParameterStore
from autopilot.service import AutopilotService
from autopilot.settings import control_settings
from autopilot.state_store import StateStore
from hfa_bus import AutopilotMode, MemoryNetwork
from hfa_harness import offline
from plant_sim.core import PlantConfig, PlantCore


def _flying_service(tmp_path, now):
    core = AutopilotCore(with_model(control_settings(ParameterStore().values()),
                                    load_design_model()))
    offline.fly(core, PlantCore(PlantConfig()), 1.0)
    assert core.modes.mode is AutopilotMode.HOLD
    return AutopilotService(MemoryNetwork().bus(), core, "vfa1", StateStore(tmp_path),
                            clock=lambda: now[0])


def test_a_sample_stepped_while_the_watchdog_waits_for_the_lock_is_no_failsafe(tmp_path):
    now = [100.0]
    service = _flying_service(tmp_path, now)
    try:
        service._last_sensor_wall = -math.inf  # as at start-up: no sample seen yet
        with service.lock:  # the first sample's step holds the lock...
            watchdog = threading.Thread(target=service._watch_data, args=(now[0],))
            watchdog.start()
            time.sleep(0.05)  # ...while the watchdog, past its first look, waits for it
            service._last_sensor_wall = now[0]
        watchdog.join(5.0)
        assert not watchdog.is_alive()
        assert service.core.modes.mode is AutopilotMode.HOLD
        assert not any("failsafe" in e for e in service.event_log)
    finally:
        service.close()


def test_no_usable_sample_for_the_timeout_is_a_failsafe(tmp_path):
    now = [100.0]
    service = _flying_service(tmp_path, now)
    try:
        service._last_sensor_wall = now[0]
        service._watch_data(now[0] + service.data_timeout_s * 0.9)
        assert service.core.modes.mode is AutopilotMode.HOLD
        service._watch_data(now[0] + service.data_timeout_s * 1.1)
        assert service.core.modes.mode is AutopilotMode.FAILSAFE
        assert any("failsafe" in e for e in service.event_log)
    finally:
        service.close()
