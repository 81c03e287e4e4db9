"""The autopilot's MAVLink endpoint: what ground stations and scripts talk to.

Layout (one module per concern; everything but ``server`` and ``demo`` is pure)::

    vehicle.py          VehicleSnapshot / VehicleControl / Outcome: the interface to the core;
                        FakeVehicle and ThreadSafeVehicle
    endpoint.py         MavlinkEndpoint: bytes in (link, peer, now_s) -> Outgoing frames;
                        dispatches to the handler modules' HANDLERS tables
    context.py          Request / Peer / HandlerContext: what a handler gets (no endpoint import)
    commands.py         COMMAND_LONG/INT handlers, acks, dedup, the long-running learn
    params_protocol.py  PARAM_* over autopilot.parameters.ParameterStore (C-cast encoding)
    streams.py          stream definitions and the per-link schedule
    telemetry.py        one builder per outgoing message; position integration; Origin
    services.py         SET_MODE, REQUEST_DATA_STREAM, TIMESYNC, PING, mission, MAVFTP NAK
    events.py           STATUSTEXT from snapshot changes
    personality.py      the ArduPlane identity (mode numbers, AUTOPILOT_VERSION)
    signing.py          MAVLink 2 signing key files and set-up
    tlog.py             .tlog writer
    links.py            LinkPlan: ports per instance
    server.py           MavlinkServer: sockets + select loop thread (the only I/O)
    demo.py             ``python -m autopilot.mavlink.demo``: the endpoint on a FakeVehicle

Integration (how the autopilot service plugs in)
------------------------------------------------
1. Implement :class:`VehicleControl` on the core (all five methods, thread-safe, never
   raising; the server calls them from its own thread)::

       snapshot() -> VehicleSnapshot           # SI units, frozen; called ~100x/s
       set_airspeed_setpoint(m_s) -> Outcome   # already bounds-checked against AS_MIN/AS_MAX
       set_mode(Mode) -> Outcome               # MANUAL / GUIDED / AUTOTUNE
       start_learning() -> Outcome             # increment snapshot.learning_episode on start
       stop_learning() -> Outcome

   Outcome is ``Outcome.ok()``, ``Outcome.denied(reason)`` or ``Outcome.busy(reason)``
   (-> MAV_RESULT_ACCEPTED / DENIED / TEMPORARILY_REJECTED; the reason goes out as STATUSTEXT,
   whole: past 50 bytes in MAVLink 2 chunks, ``telemetry.statustexts``).
   A learning run ends when ``learning_phase`` (a ``LearningStatus``, also ``IRL_STATUS``'s
   value) leaves WAITING_STEADY/EXCITING/SOLVING: APPLIED gives the MAV_CMD_USER_1 requester
   ACCEPTED, REJECTED or IDLE gives FAILED.
   If the core has no lock of its own, wrap it: ``ThreadSafeVehicle(core)``.

2. Build the parameters once, on the state directory, and write the learning results into them
   (read-only for ground stations, echoed as PARAM_VALUE to every link on change)::

       store = StateStore(state_dir)                # reuse for the gain / learning data records
       params = ParameterStore(store)               # params.load_error: report if non-empty
       params.set_many_internal({gain_name(i, j): K[i][j] ... , "IRL_K_VALID": 1,
                                 "IRL_STATUS": int(LearningStatus.APPLIED), "IRL_ITERS": n,
                                 "IRL_ERR": err})
       params.add_listener(lambda name, value: ...)  # the core reacts to GCS changes

3. Start the server with a link plan and clocks (monotonic for scheduling: heartbeats are 1 Hz
   on it whatever the simulation does; wall time for SYSTEM_TIME, signing and the tlog)::

       server = MavlinkServer(vehicle, params, LinkPlan.for_instance(n),
                              clock=time.monotonic, unix_time=time.time,
                              signing_key=load_key(path) if path else None,
                              tlog_path=tlog or None)
       server.start()          # binds all sockets (OSError if a port is taken), starts a thread
       server.endpoint.announce("Plant connected", mavlink.MAV_SEVERITY_INFO)  # any thread
       server.stop()

   Or drive :class:`MavlinkEndpoint` yourself (``open_link``, ``receive``, ``tick``,
   ``next_due_s``) with your own transport; it never touches a socket or a clock.
"""

from autopilot.mavlink.endpoint import EndpointConfig, MavlinkEndpoint, Outgoing
from autopilot.mavlink.links import LinkPlan
from autopilot.mavlink.server import MavlinkServer
from autopilot.mavlink.signing import load_key
from autopilot.mavlink.telemetry import Origin
from autopilot.mavlink.vehicle import (
    ControlSurfaces,
    FakeVehicle,
    Mode,
    Outcome,
    Result,
    ThreadSafeVehicle,
    VehicleControl,
    VehicleSnapshot,
)
from autopilot.parameters import LearningStatus

__all__ = [
    "ControlSurfaces", "EndpointConfig", "FakeVehicle", "LearningStatus", "LinkPlan",
    "MavlinkEndpoint", "MavlinkServer", "Mode", "Origin", "Outcome", "Outgoing", "Result",
    "ThreadSafeVehicle", "VehicleControl", "VehicleSnapshot", "load_key",
]
