"""The plant's event-driven lockstep on a real zenoh session (issue 4): it advances exactly
when the command for the awaited step arrives, holds the last command on a timeout and says
so, and serves pause, resume and reset between steps. A test peer plays the autopilot."""

from __future__ import annotations

import math
import threading
import time

import pytest

from hfa_bus import (
    ActuatorCommand,
    Keys,
    SimAction,
    SimControl,
    SyncMode,
    WatchdogState,
    ZenohBus,
    ZenohConfig,
    decode_floats,
    encode,
    publish_message,
)
from hfa_bus import Sensors as SensorsMsg
from hfa_bus.units import LBF_TO_N
from plant_sim.core import PlantConfig
from plant_sim.service import PlantService
from plant_sim.trim import trim_at

pytestmark = pytest.mark.integration
K = Keys("vfa1")


def _wait(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.005)
    raise AssertionError(f"timed out waiting for {what}")


def test_event_driven_lockstep_steps_times_out_pauses_and_resets():
    trim_u = trim_at(math.radians(5.0)).u
    with ZenohBus.open(ZenohConfig()) as bus:
        answering = threading.Event()
        answering.set()
        seen: list[int] = []

        def autopilot(_key, payload):  # answers every Sensors step with the trim command
            step = decode_floats(payload, SensorsMsg).header.step
            seen.append(step)
            if answering.is_set():
                bus.publish(K.actuator_cmd, encode(ActuatorCommand(
                    step, 0, trim_u[0] * LBF_TO_N, *map(float, trim_u[1:]))))

        bus.subscribe(K.sensors, autopilot)
        plant = PlantService(bus, PlantConfig(sync=SyncMode.LOCKSTEP, lockstep_timeout_s=0.05))
        assert plant._event_driven  # zenoh delivers on its own threads
        worker = threading.Thread(target=plant.run, daemon=True)
        worker.start()
        try:
            _wait(lambda: plant.core.step >= 300, 20, "300 lockstep steps")
            assert plant.core.command_timeouts == 0
            assert plant.core.watchdog is WatchdogState.COMMANDED
            # every step was published once and answered once, in order
            assert seen[:300] == list(range(300))

            answering.clear()  # the autopilot stops answering: timeouts, last command held
            before = plant.core.step
            _wait(lambda: plant.core.command_timeouts >= 3, 10, "three lockstep timeouts")
            assert plant.core.step >= before + 3
            assert plant.core.watchdog is WatchdogState.HOLDING_LAST

            publish_message(bus, K, SimControl(0, 0, SimAction.PAUSE, 0, math.nan, math.nan))
            _wait(lambda: plant.core.paused, 5, "pause")
            paused_at = plant.core.step
            time.sleep(0.3)  # longer than several timeouts: a paused plant does not step
            assert plant.core.step == paused_at

            answering.set()
            publish_message(bus, K, SimControl(0, 0, SimAction.RESUME, 0, math.nan, math.nan))
            _wait(lambda: plant.core.step >= paused_at + 50, 10, "steps after resume")

            publish_message(bus, K, SimControl(0, 0, SimAction.RESET_TO_TRIM, 0,
                                               math.radians(5.0), math.nan))
            _wait(lambda: 0 in seen[paused_at + 1:], 10, "step 0 published after the reset")
            _wait(lambda: plant.core.step >= 20, 10, "steps after the reset")
        finally:
            plant.stop()
            worker.join(timeout=5)
            plant.close()
        assert not worker.is_alive()
