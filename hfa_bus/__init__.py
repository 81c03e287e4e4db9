"""The bus contract shared by the plant, the autopilot and hardware-in-the-loop devices.

Messages (each defined once in :mod:`hfa_bus.messages`; SI units, float64,
fixed little-endian layout)::

    Sensors, SensorBurst, ActuatorCommand, PlantStatus, GroundTruth, SimControl,
    SimSensors, AutopilotStatus

Codec (pure)::

    encode(msg) -> bytes
    decode(data, expected=None) -> msg          # raises DecodeError(reason)
    DropCounter(name).decode(data, expected)    # -> msg | None, counts + logs, never raises

Keys::

    Keys("vfa1").sensors  == "hfa/vfa1/@v1/sensors"   (also actuator_cmd, plant_status,
    ground_truth, sim_control, autopilot_status, alive_plant, alive_autopilot, topic(msg))

Transport (bytes; services take a ``Bus`` argument)::

    Bus: publish(key, payload, delivery=None), subscribe(key, cb) -> Handle,
         subscribe_polled(key, capacity) -> Polled (drain()),
         declare_liveliness(token) -> Handle, watch_liveliness(key, on_change) -> Handle, close()
    MemoryNetwork().bus()                       # in-memory, deterministic, for unit tests
    ZenohBus.open(ZenohConfig(...)) / open_with_retry(config, timeout_s)

Typed helpers: ``publish_message(bus, keys, msg)``, ``subscribe_messages(bus, key, cls, cb)``,
``MessageQueue(bus, key, cls).get(timeout=...)`` (the lockstep pattern),
``PolledMessages(bus, key, cls).drain()`` (a real-time loop reading once per tick).

Command line: ``python -m hfa_bus router | doc | c-header``.
"""

from hfa_bus.channel import MessageQueue, PolledMessages, publish_message, subscribe_messages
from hfa_bus.codec import (
    DecodeError,
    DecodeReason,
    DropCounter,
    EncodeError,
    FloatView,
    decode,
    decode_floats,
    encode,
    encode_floats,
)
from hfa_bus.keys import InvalidVehicleName, Keys
from hfa_bus.memory import MemoryBus, MemoryNetwork
from hfa_bus.messages import (
    ACTUATOR_FIELDS,
    ACTUATOR_RATE_FIELDS,
    ACTUATOR_WATCHDOG_S,
    DEFAULT_LOCKSTEP_TIMEOUT_S,
    FULL_STATE_VALID,
    OUTPUT_ONLY_VALID,
    STATE_DERIVATIVE_FIELDS,
    STATE_FIELDS,
    ActuatorCommand,
    AutopilotMode,
    AutopilotStatus,
    GroundTruth,
    LearningPhase,
    MeasurementMode,
    PlantModel,
    PlantStatus,
    SensorBurst,
    Sensors,
    SensorSetId,
    SensorValid,
    SimAction,
    SimControl,
    SimSensors,
    SyncMode,
    WatchdogState,
)
from hfa_bus.transport import Bus, Delivery, Handle
from hfa_bus.zenoh_bus import BusOpenError, ZenohBus, ZenohConfig, open_with_retry

__all__ = [
    "ACTUATOR_FIELDS", "ACTUATOR_RATE_FIELDS", "ACTUATOR_WATCHDOG_S",
    "DEFAULT_LOCKSTEP_TIMEOUT_S", "FULL_STATE_VALID", "OUTPUT_ONLY_VALID",
    "STATE_DERIVATIVE_FIELDS", "STATE_FIELDS",
    "ActuatorCommand", "AutopilotMode", "AutopilotStatus", "Bus", "BusOpenError",
    "DecodeError", "DecodeReason", "Delivery", "DropCounter", "EncodeError", "GroundTruth",
    "Handle", "InvalidVehicleName", "Keys", "LearningPhase", "MeasurementMode", "MemoryBus",
    "MemoryNetwork", "MessageQueue", "PlantModel", "PolledMessages", "PlantStatus",
    "SensorValid", "Sensors",
    "SensorBurst", "SensorSetId", "SimAction", "SimControl", "SimSensors", "SyncMode",
    "WatchdogState", "ZenohBus",
    "ZenohConfig",
    "FloatView", "decode", "decode_floats", "encode", "encode_floats", "open_with_retry",
    "publish_message", "subscribe_messages",
]
