"""The real-time plant compiles its numba paths before its loop (``warm_up_compiled``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

_PROBE = """
import importlib, json, pkgutil
import plant_sim
from numba.core.registry import CPUDispatcher
from hfa_bus import SyncMode
from plant_sim.core import PlantConfig, warm_up_compiled
mods = [importlib.import_module(f"plant_sim.{m.name}")
        for m in pkgutil.iter_modules(plant_sim.__path__) if m.name not in ("__main__", "plots")]
jitted = {f"{m.__name__}.{n}": f for m in mods for n, f in vars(m).items()
          if isinstance(f, CPUDispatcher) and f.__module__ == m.__name__}
def compiled():
    return {n: len(f.signatures) for n, f in jitted.items()}
before = compiled()
warm_up_compiled(PlantConfig(sync=SyncMode.REALTIME))
warm = compiled()
from plant_sim.core import PlantCore
core = PlantCore(PlantConfig(sync=SyncMode.REALTIME))  # what the loop then does, twice
for _ in range(2):
    core.sensors_payload(); core.apply_command_imperial(core.step, core.trim.u + 0.01)
    core.advance(); core.burst_payload(); core.ground_truth_payload(); core.hold_trim()
    core.advance()
print(json.dumps({"before": before, "warm": warm, "flown": compiled()}))
"""


def test_after_the_warm_up_the_loops_paths_compile_nothing_in_a_fresh_interpreter():
    out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                         timeout=300, check=True).stdout
    got = json.loads(out.strip().splitlines()[-1])
    assert len(got["before"]) >= 8, got  # model, simulate, atmosphere, actuators, boundary
    assert not any(got["before"].values()), got  # importing compiles nothing
    assert any(got["warm"].values()), got
    # Flying the loop's paths after the warm-up compiles nothing more.
    assert got["flown"] == got["warm"], got


_SERVICE_PROBE = _PROBE.split("before = compiled()")[0] + """
before = compiled()
from plant_sim.service import PlantService
from tests.unit.bus.test_memory_bus import MemoryNetwork
plant = PlantService(MemoryNetwork().bus(), PlantConfig(sync=SyncMode.REALTIME))
plant.run(max_steps=0)
core = plant.core
untouched = [core.step, core.commands_applied, core.command_timeouts]
warm = compiled()
for _ in range(2):  # the loop's paths, on the service's own core
    core.sensors_payload(); core.apply_command_imperial(core.step, core.trim.u + 0.01)
    core.advance(); core.burst_payload(); core.ground_truth_payload(); core.hold_trim()
    core.advance()
plant.close()
print(json.dumps({"before": before, "warm": warm, "flown": compiled(), "untouched": untouched}))
"""


def test_the_real_time_service_warms_up_on_a_throwaway_core():
    # In a fresh interpreter (in this one earlier tests may have compiled everything): the
    # service's run() compiles the loop's paths before its first step, on a throwaway core
    # (its own is untouched), so that flying them afterwards compiles nothing more.
    root = Path(__file__).resolve().parents[3]
    out = subprocess.run([sys.executable, "-c", _SERVICE_PROBE], capture_output=True,
                         text=True, timeout=300, check=True, cwd=root,
                         env={**os.environ, "PYTHONPATH": str(root)}).stdout
    got = json.loads(out.strip().splitlines()[-1])
    assert not any(got["before"].values()), got
    assert got["untouched"] == [0, 0, 0], got
    compiled = {n for n, k in got["warm"].items() if k}
    # measured: the loop's six (actuators.clamp_command, ramp_slew, boundary._fill_sensors,
    # _fill_burst, model.rhs_into, simulate.rk4_advance), one signature each
    assert {"plant_sim.model.rhs_into", "plant_sim.simulate.rk4_advance",
            "plant_sim.boundary._fill_sensors", "plant_sim.boundary._fill_burst"} <= compiled, got
    assert got["flown"] == got["warm"], got  # nothing left to compile: the warm-up ran
