"""The service's hand-off to the solver process (issue 12): one solve per episode, the
result applied only after its records are saved. A second solve of the same episode was
submitted while the saves were pending (the core shows SOLVING until the result is handed
over); its late result then met the next run ("learning result discarded"), and after 34
of 50 runs the learning stalled."""

from __future__ import annotations

from concurrent.futures import Future

from autopilot.baseline import load_design_model, with_model
from autopilot.boundary import burst_from_message, command_message, measurement_from_sensors
from autopilot.core import AutopilotCore
from autopilot.parameters import ParameterStore
from autopilot.service import AutopilotService
from autopilot.settings import control_settings
from autopilot.state_store import StateStore
from hfa_bus import AutopilotMode, MemoryNetwork
from hfa_harness import offline
from plant_sim.core import PlantConfig, PlantCore


class FakeSolver:
    """Solves at once in this process; saves complete only when ``release()`` is called."""

    def __init__(self) -> None:
        self.solves = 0
        self.saves: list[tuple[Future, str]] = []

    def submit(self, kind, *args) -> Future:
        fut: Future = Future()
        if kind == "solve":
            self.solves += 1
            (job,) = args
            fut.set_result((job.run(), 0.0))
        else:
            self.saves.append((fut, args[0]))
        return fut

    def release(self) -> None:
        for fut, _ in self.saves:
            if not fut.done():
                fut.set_result(None)

    def close(self) -> None:
        pass


def _core_with_a_full_window() -> AutopilotCore:
    s = with_model(control_settings(ParameterStore().values()), load_design_model())
    core = AutopilotCore(s)
    plant = PlantCore(PlantConfig())
    offline.fly(core, plant, s.steady_time_s + 1.0)
    assert core.start_learning().accepted
    for _ in range(10_000):  # until the window is full (no solving here: see offline.step)
        msg = plant.sensors()
        burst = burst_from_message(plant.burst()) if plant.step else None
        u = core.step(measurement_from_sensors(msg), burst)
        plant.apply_command(command_message(msg.step, msg.time_ns, u))
        plant.advance()
        if core.pending_solve() is not None:
            return core
    raise AssertionError("the learning window never filled")


def test_one_solve_per_episode_and_the_result_waits_for_its_records(tmp_path):
    core = _core_with_a_full_window()
    solver = FakeSolver()
    service = AutopilotService(MemoryNetwork().bus(), core, "vfa1", StateStore(tmp_path),
                               solver=solver)
    try:
        service._service_learning()  # the job goes out
        service._service_learning()  # its result is in: records go to the worker
        assert solver.solves == 1 and {name for _, name in solver.saves} == {
            "last_episode", "learned_gain"}
        for _ in range(20):  # the saves take a while: no second solve meanwhile
            service._service_learning()
            service._service_saves()
        assert solver.solves == 1
        assert core.modes.mode is AutopilotMode.LEARNING  # not applied before it is saved
        solver.release()
        service._service_saves()
        assert core.modes.mode is AutopilotMode.HOLD_LEARNED, core.events
        for _ in range(5):
            service._service_learning()
            service._service_saves()
        assert solver.solves == 1
        assert not any("discarded" in e for e in core.events), core.events
    finally:
        service.close()
