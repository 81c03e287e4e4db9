"""The autopilot's core and the plant's core in one loop, without the bus (tests, ladders).

The services' own code, stepped in lockstep: the same data as through zenoh, hundreds of
times faster than real time. A learning job is solved on the spot, as the solver process
would (``SolveJob.run``).
"""

from __future__ import annotations

from autopilot.boundary import burst_from_message, command_message, measurement_from_sensors
from autopilot.core import AutopilotCore
from plant_sim.core import PlantCore


def advance(core: AutopilotCore, plant: PlantCore) -> None:
    """One sensor period: Sensors (and the burst) in, the command out, the plant advanced."""
    msg = plant.sensors()
    burst = burst_from_message(plant.burst()) if plant.step else None
    u = core.step(measurement_from_sensors(msg), burst)
    plant.apply_command(command_message(msg.step, msg.time_ns, u))
    plant.advance()


def step(core: AutopilotCore, plant: PlantCore) -> None:
    """:func:`advance`, then a pending learning job solved."""
    advance(core, plant)
    job = core.pending_solve()
    if job is not None:
        core.finish_learning(job.run())


def fly(core: AutopilotCore, plant: PlantCore, seconds: float, on_step=None) -> None:
    """``seconds`` of flight (``on_step()`` after each period)."""
    for _ in range(int(round(seconds / plant.config.sensor_period_s))):
        step(core, plant)
        if on_step is not None:
            on_step()
