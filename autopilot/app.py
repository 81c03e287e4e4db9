"""Assembly of the autopilot process: parameters, core, bus, MAVLink server.

``build_autopilot`` is what ``python -m autopilot run`` and the tests use; it
owns no thread itself (the caller runs ``service.run()`` and stops it).
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from pathlib import Path

from autopilot import methods
from autopilot.baseline import load_design_model, with_model
from autopilot.core import AutopilotCore
from autopilot.parameters import ParameterStore
from autopilot.records import load_learned_gain
from autopilot.service import AutopilotService
from autopilot.settings import control_settings
from autopilot.sim_eta import PARAM as SIM_ETA_PARAM
from autopilot.sim_eta import SimEtaBinding
from autopilot.state_store import StateStore
from hfa_bus import Bus
from hfa_bus.units import M_TO_FT

log = logging.getLogger("autopilot.app")


@dataclass
class Autopilot:
    service: AutopilotService
    params: ParameterStore
    mavlink: object | None = None

    def close(self) -> None:
        if self.mavlink is not None:
            self.mavlink.stop()
        self.service.close()


def build_autopilot(bus: Bus, vehicle: str, state_dir: str | Path, *,
                    model_path: str | None = None, algorithm: int | None = None,
                    mavlink_plan=None, tlog_path: str | None = None,
                    signing_key: bytes | None = None, seed: int = 0,
                    solver_process: bool = False,
                    method_plugins: tuple[str, ...] = ()) -> Autopilot:
    """Parameters (persisted in ``state_dir``), core with the stored learned gain, service,
    and (if ``mavlink_plan`` is given) the MAVLink server, started. ``solver_process``:
    learning solves and records in a process of their own (``autopilot.solver_process``:
    what the entry points use; tests on the in-memory bus keep them in a thread).
    ``method_plugins``: learning methods to register (``package.module:attribute``, see
    ``autopilot.methods``) besides the installed packages' entry points; ``IRL_METHOD``
    admits their numbers. A plugin that cannot be loaded is a ValueError."""
    try:
        methods.load_entry_points()
        for spec in method_plugins:
            methods.load_plugin(spec)
    except (ImportError, AttributeError, TypeError, ValueError) as exc:
        raise ValueError(f"learning method plugin: {exc}") from exc
    store = StateStore(state_dir)
    params = ParameterStore(store, methods.parameter_definitions())
    if params.load_error:
        log.warning("parameters: %s", params.load_error)
    if algorithm is not None:
        result = params.set("IRL_ALGO", algorithm)
        if not result.ok:
            raise ValueError(f"algorithm {algorithm}: {result.reason}")
    values = params.values()
    model = load_design_model(model_path)
    settings = with_model(control_settings(values, seed=seed), model)
    learned = load_learned_gain(store, settings.algorithm, settings.n_z())
    core = AutopilotCore(settings, setpoint_ft_s=float(values["AS_CRUISE"]) * M_TO_FT,
                         learned_K=learned)
    solver = None
    if solver_process:
        from autopilot.solver_process import SolverProcess

        solver = SolverProcess(state_dir)
        solver.start()  # now: a spawned interpreter takes about a second to be ready
    service = AutopilotService(bus, core, vehicle, store, solver=solver)
    if learned is not None:
        log.info("learned gain reloaded from %s", store.path("learned_gain"))

    # Set while THIS thread puts a refused CTRL_BASELINE back (thread-local: a ground
    # station's write on another thread meanwhile is not an echo).
    reverting = threading.local()
    sim_eta = SimEtaBinding(params, service.request_trim_move, lambda: (
        None if service.plant_status is None else service.plant_status.eta0_rad),
        service.emit)

    def on_param_change(name: str, value) -> None:
        # Read-only parameters are the autopilot's own outputs (learned gain, status);
        # telemetry rates belong to the MAVLink endpoint. Neither changes the control law.
        if params.definition(name).read_only or name.startswith("TEL_"):
            return
        if name == SIM_ETA_PARAM:
            sim_eta.on_param_change(name, value)
            return
        if name in ("SIM_SENSORS", "SIM_SNS_SCALE"):
            values = params.values()
            service.request_sensor_set(int(values["SIM_SENSORS"]),
                                       float(values["SIM_SNS_SCALE"]))
            return
        if name == "CTRL_BASELINE":
            if getattr(reverting, "active", False):
                return
            with service.lock:
                outcome = core.request_baseline() if value else core.request_hold()
            if not outcome.accepted:  # put the parameter back: it must say what flies
                log.warning("CTRL_BASELINE=%s refused: %s", value, outcome.reason)
                reverting.active = True
                try:
                    params.set_internal("CTRL_BASELINE", 0 if value else 1)
                finally:
                    reverting.active = False
            return
        with service.lock:
            outcome = core.reconfigure(with_model(control_settings(params.values(), seed=seed),
                                                  model))
        if not outcome.accepted:
            log.warning("parameter %s not applied now: %s", name, outcome.reason)

    params.add_listener(on_param_change)
    service.tick_hooks.append(lambda: sim_eta.tick(service.clock()))
    app = Autopilot(service, params)
    if mavlink_plan is not None:
        from autopilot.mavlink.server import MavlinkServer
        from autopilot.vehicle_adapter import AutopilotVehicle

        vehicle_view = AutopilotVehicle(service, params)
        # The mirror (IRL_K*, IRL_STATUS) before the first ground station can ask: read-only
        # outputs are not kept in the parameter file, the learned gain is.
        vehicle_view.publish_learning_parameters()
        server = MavlinkServer(vehicle_view, params, mavlink_plan, signing_key=signing_key,
                               tlog_path=tlog_path)
        server.start()
        app.mavlink = server
        service.on_event = _statustext_forwarder(server)
    return app


def _statustext_forwarder(server):
    """Events of the service become STATUSTEXT on every link (warnings for bad news)."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    def forward(text: str) -> None:
        bad = any(w in text for w in ("rejected", "failsafe", "lost", "NOT", "aborted"))
        severity = mavlink.MAV_SEVERITY_WARNING if bad else mavlink.MAV_SEVERITY_INFO
        server.endpoint.announce(text, severity)  # whole: long texts go out in chunks
    return forward
