"""SensorBursts only while somebody reads them (issue 13, CPU per vehicle).

The burst (the sub-samples of a step) was half of an idle vehicle's per-step messages; an
autopilot on Algorithm 1 needs it only for a learning run's integrals. The autopilot
subscribes while its core wants bursts, the plant publishes them only while it has a
subscriber. Memory bus, the cores stepped in a loop; the clock is a list the test moves.
"""

from __future__ import annotations

from autopilot.baseline import load_design_model, with_model
from autopilot.burst_feed import BURST_START_WAIT_S
from autopilot.core import AutopilotCore
from autopilot.parameters import ParameterStore
from autopilot.service import AutopilotService
from autopilot.settings import control_settings
from autopilot.state_store import StateStore
from hfa_bus import AutopilotMode, Keys, MemoryNetwork, SensorBurst, Sensors, SyncMode
from hfa_bus.channel import MessageQueue
from hfa_harness import offline
from plant_sim.core import PlantConfig, PlantCore
from plant_sim.service import PlantService

K = Keys("vfa1")


def _core(algorithm: int) -> AutopilotCore:
    values = ParameterStore().values()
    values["IRL_ALGO"] = algorithm
    return AutopilotCore(with_model(control_settings(values), load_design_model()))


def _service(tmp_path, algorithm: int, now: list[float]):
    """An autopilot service on a memory bus, its clock ``now[0]``; and a probe of that bus."""
    net = MemoryNetwork()
    service = AutopilotService(net.bus(), _core(algorithm), "vfa1", StateStore(tmp_path),
                               clock=lambda: now[0])
    return service, net.bus()


def test_the_plant_publishes_bursts_only_while_somebody_subscribes():
    net = MemoryNetwork()
    now = [0.0]
    plant = PlantService(net.bus(), PlantConfig(sync=SyncMode.REALTIME, speed_factor=1000.0),
                         clock=lambda: now[0], sleep=lambda s: now.__setitem__(0, now[0] + s))
    built = [0]
    payload = plant.core.burst_payload

    def counted():
        built[0] += 1
        return payload()

    plant.core.burst_payload = counted
    sensors = MessageQueue(net.bus(), K.sensors, Sensors)
    try:
        plant.run(max_steps=5)
        assert len(sensors.drain()) == 5 and built[0] == 0  # nobody reads bursts: none built
        bursts = MessageQueue(net.bus(), K.sensor_burst, SensorBurst)
        plant.run(max_steps=5)
        got = bursts.drain()
        assert built[0] == 5 and [b.step for b in got] == [m.step for m in sensors.drain()]
        bursts.close()
        plant.run(max_steps=5)
        assert built[0] == 5 and len(sensors.drain()) == 5
    finally:
        sensors.close()
        plant.close()


def test_algorithm1_subscribes_to_bursts_for_a_learning_run_only(tmp_path):
    now = [100.0]
    service, probe = _service(tmp_path, 1, now)
    core = service.core
    try:
        assert not core.wants_bursts() and not probe.has_subscribers(K.sensor_burst)
        offline.fly(core, PlantCore(PlantConfig()), core.s.steady_time_s + 1.0)
        service._last_sensor_wall = now[0]  # sensors are coming (no plant process here)
        assert service.start_learning().accepted
        assert core.modes.mode is AutopilotMode.LEARNING and core.wants_bursts()
        assert probe.has_subscribers(K.sensor_burst)
        assert core.stop_learning().accepted
        service.bursts.sync()  # the learning request's hold has not expired yet
        assert probe.has_subscribers(K.sensor_burst)
        now[0] += BURST_START_WAIT_S + 1.5
        service.bursts.sync()  # the loop's housekeeping, after the hold
        assert not probe.has_subscribers(K.sensor_burst)
        assert service.bursts.for_step(1) is None  # and no step waits for a burst
    finally:
        service.close()


def test_a_refused_learning_request_drops_its_burst_subscription_after_the_hold(tmp_path):
    now = [100.0]
    service, probe = _service(tmp_path, 1, now)
    try:
        service._last_sensor_wall = now[0]
        outcome = service.start_learning()  # never flown: not steady
        assert not outcome.accepted and outcome.reason
        now[0] += BURST_START_WAIT_S + 1.5
        service.bursts.sync()
        assert not probe.has_subscribers(K.sensor_burst)
    finally:
        service.close()


def test_algorithm2_keeps_its_burst_subscription_its_filters_take_every_sub_sample(tmp_path):
    service, probe = _service(tmp_path, 2, [100.0])
    core = service.core
    try:
        assert core.wants_bursts() and probe.has_subscribers(K.sensor_burst)
        service.bursts.sync()
        assert probe.has_subscribers(K.sensor_burst)
    finally:
        service.close()
    assert not probe.has_subscribers(K.sensor_burst)  # closed with the service
