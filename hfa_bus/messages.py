"""Every bus message, defined once.

Each message is a frozen dataclass whose fields carry their wire type, SI unit,
meaning and valid range as ``dataclasses.field`` metadata. The codec
(:mod:`hfa_bus.codec`), the contract document (:mod:`hfa_bus.doc`) and the C
header (:mod:`hfa_bus.c_header`) all derive from these classes through
:func:`spec`; nothing about a layout is written anywhere else.

Wire layout (all little-endian, fixed size, no padding)::

    offset  size  field
    0       4     magic      b"HFA1"
    4       2     version    major * 256 + minor  (LAYOUT_VERSION)
    6       2     type id    MessageSpec.type_id
    8       8     step       uint64  (meaning per message, see its docstring)
    16      8     time_ns    int64   simulation time in ns
    24      ...   body fields in declaration order

A minor version may only append body fields; a change to an existing field is
a new major version, which also changes the ``@v<major>`` chunk of every key.
"""

from __future__ import annotations

import dataclasses
import enum
import inspect
import math
from dataclasses import dataclass
from typing import Any

MAGIC = b"HFA1"
"""Four bytes at the start of every payload."""

LAYOUT_MAJOR = 1
"""Incompatible layout changes bump this; it is also the ``@v1`` chunk of every key."""

LAYOUT_MINOR = 0
"""Appended fields bump this; decoders accept a newer minor and ignore the appended tail."""

LAYOUT_VERSION = LAYOUT_MAJOR * 256 + LAYOUT_MINOR
"""The u16 written at offset 4 of every header."""

# Timing rules of the contract (the document is generated from these values).
ACTUATOR_WATCHDOG_S = 0.2
"""Real time: with no valid command for this long the plant holds the trim actuators."""
DEFAULT_LOCKSTEP_TIMEOUT_S = 0.5
"""Lockstep: default wait (wall time) for the command answering the current step."""
LIVELINESS_LEASE_MS = 1000
"""Zenoh link lease: a frozen peer's liveliness token disappears after about this long."""

# Wire types: struct format character, size in bytes, C type, Python type, bounds.
_WIRE_TYPES: dict[str, tuple[str, int, str, type]] = {
    "u8": ("B", 1, "uint8_t", int),
    "u16": ("H", 2, "uint16_t", int),
    "u32": ("I", 4, "uint32_t", int),
    "u64": ("Q", 8, "uint64_t", int),
    "i64": ("q", 8, "int64_t", int),
    "f64": ("d", 8, "double", float),
}


class MeasurementMode(enum.IntEnum):
    """What a ``Sensors`` message measures (seed paper: full-state vs output feedback)."""

    FULL_STATE = 0
    """All of x_p = [V, alpha, h, theta, q, eta, eta_dot] and its derivative are valid."""
    OUTPUT_ONLY = 1
    """Only the airspeed V and its derivative are valid; the other signals are NaN."""


class SensorValid(enum.IntFlag):
    """Bits of ``Sensors.valid_mask``: bit i set = state i and its derivative are valid;
    bit 8 + i set (``NO_D_*``) = state i is, but its derivative is not measured (a real
    sensor set has no sensor for it: it is sent as NaN and the consumer estimates it).

    An invalid signal is also sent as NaN, but the mask is authoritative.
    """

    AIRSPEED = 1 << 0
    ALPHA = 1 << 1
    ALTITUDE = 1 << 2
    THETA = 1 << 3
    Q = 1 << 4
    ETA = 1 << 5
    ETA_DOT = 1 << 6
    NO_D_AIRSPEED = 1 << 8
    NO_D_ALPHA = 1 << 9
    NO_D_ALTITUDE = 1 << 10
    NO_D_THETA = 1 << 11
    NO_D_Q = 1 << 12
    NO_D_ETA = 1 << 13
    NO_D_ETA_DOT = 1 << 14


NO_DERIVATIVE_SHIFT = 8
"""``SensorValid.NO_D_*`` of state i is bit ``NO_DERIVATIVE_SHIFT + i``."""
FULL_STATE_VALID = SensorValid(0x7F)
"""``valid_mask`` of a full-state ``Sensors`` message."""
OUTPUT_ONLY_VALID = SensorValid.AIRSPEED
"""``valid_mask`` of an output-only ``Sensors`` message."""


class SyncMode(enum.IntEnum):
    """How the plant advances time."""

    LOCKSTEP = 0
    """One sensor period per command answering the current step (faster than real time)."""
    REALTIME = 1
    """Wall clock times the speed factor; the latest command is held."""


class PlantModel(enum.IntEnum):
    """Which dynamics the plant integrates."""

    NONLINEAR = 0
    LINEAR = 1
    """The linearisation at the eta0 trim."""


class WatchdogState(enum.IntEnum):
    """What the plant does with its actuator command input."""

    COMMANDED = 0
    """Commands arrive in time and are applied."""
    HOLDING_TRIM = 1
    """Real time: no valid command for ACTUATOR_WATCHDOG_S; trim actuators held."""
    HOLDING_LAST = 2
    """Lockstep: the command for the current step timed out; the last command is held."""
    NO_COMMAND_YET = 3
    """No command received since start or reset; trim actuators held."""


class SimAction(enum.IntEnum):
    """``SimControl.action``."""

    RESET_TO_TRIM = 0
    """Reset the plant to the trim at ``eta_rad`` (step counter and time restart at 0)."""
    PAUSE = 1
    RESUME = 2
    SET_SPEED = 3
    """Real time: set the speed factor to ``speed_factor``."""
    SET_ETA = 4
    """Move the airframe's trim dihedral to ``eta_rad`` in flight (no reset): the plant
    shifts thrust, centre aileron and outer elevator to the new trim's, ramped (as a
    payload shift would); the autopilot keeps flying."""


class AutopilotMode(enum.IntEnum):
    """``AutopilotStatus.mode``: the autopilot's mode machine."""

    NO_PLANT = 0
    HOLD = 1
    LEARNING = 2
    HOLD_LEARNED = 3
    BASELINE = 4
    FAILSAFE = 5


class LearningPhase(enum.IntEnum):
    """``AutopilotStatus.learning_phase``."""

    IDLE = 0
    STEADY_CHECK = 1
    EXCITATION = 2
    SOLVING = 3
    APPLIED = 4
    REJECTED = 5


@dataclass(frozen=True)
class FieldSpec:
    """One wire field: name, wire type, SI unit, meaning, valid range, byte offset."""

    name: str
    wire: str
    unit: str
    meaning: str
    lo: float
    hi: float
    offset: int
    enum: type[enum.IntEnum] | type[enum.IntFlag] | None = None

    @property
    def size(self) -> int:
        return _WIRE_TYPES[self.wire][1]

    @property
    def struct_char(self) -> str:
        return _WIRE_TYPES[self.wire][0]

    @property
    def c_type(self) -> str:
        return _WIRE_TYPES[self.wire][2]

    @property
    def is_float(self) -> bool:
        return self.wire == "f64"

    def range_text(self) -> str:
        """Human-readable range, e.g. ``[0, 120]`` or the enum's names."""
        if self.enum is not None:
            return ", ".join(f"{m.value}={m.name}" for m in self.enum)  # type: ignore[union-attr]
        if math.isinf(self.lo) and math.isinf(self.hi):
            return "any"
        return f"[{_fmt(self.lo)}, {_fmt(self.hi)}]"


@dataclass(frozen=True)
class MessageSpec:
    """A message's identity and layout, derived from its dataclass."""

    cls: type
    name: str
    type_id: int
    key_suffix: str
    direction: str
    doc: str
    step_meaning: str
    fields: tuple[FieldSpec, ...]
    """Header fields ``step`` and ``time_ns`` first, then the body fields."""

    @property
    def size(self) -> int:
        return HEADER_SIZE + sum(f.size for f in self.body)

    @property
    def body(self) -> tuple[FieldSpec, ...]:
        return self.fields[2:]


HEADER_SIZE = 24
"""magic (4) + version (2) + type (2) + step (8) + time_ns (8)."""


def _fmt(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:g}"


def _wire(wire: str, unit: str, meaning: str, lo: float = -math.inf, hi: float = math.inf,
          enum_cls: type | None = None, signal: str | None = None) -> Any:
    """A dataclass field carrying its wire description as metadata."""
    if wire not in _WIRE_TYPES:
        raise ValueError(f"unknown wire type {wire!r}")
    meta = {"wire": wire, "unit": unit, "meaning": meaning, "lo": lo, "hi": hi,
            "enum": enum_cls, "signal": signal}
    return dataclasses.field(metadata=meta)


def f64(unit: str, meaning: str, lo: float = -math.inf, hi: float = math.inf) -> Any:
    """A float64 field in SI ``unit``."""
    return _wire("f64", unit, meaning, lo, hi)


def u32_enum(enum_cls: type, meaning: str) -> Any:
    """A uint32 field holding an IntEnum / IntFlag value."""
    return _wire("u32", "-", meaning, 0, 2**32 - 1, enum_cls)


def u64(unit: str, meaning: str) -> Any:
    return _wire("u64", unit, meaning, 0, 2**64 - 1)


def _step(meaning: str) -> Any:
    return _wire("u64", "-", meaning, 0, 2**64 - 1)


def _time_ns() -> Any:
    return _wire("i64", "ns", "simulation time (not wall time)", -(2**63), 2**63 - 1)


_REGISTRY: dict[type, MessageSpec] = {}


def message(type_id: int, key: str, direction: str, step: str):
    """Class decorator: register a frozen dataclass as bus message ``type_id`` on key ``key``."""

    def register(cls: type) -> type:
        cls = dataclass(frozen=True, slots=True)(cls)
        fields = []
        offset = 8  # step and time_ns sit at header offsets 8 and 16
        for f in dataclasses.fields(cls):
            m = f.metadata
            if "wire" not in m:
                raise TypeError(f"{cls.__name__}.{f.name} has no wire description")
            if m["signal"] not in (None, f.name):
                raise TypeError(f"{cls.__name__}.{f.name} describes signal {m['signal']}")
            meaning = step if f.name == "step" else m["meaning"]
            fields.append(FieldSpec(f.name, m["wire"], m["unit"], meaning, m["lo"],
                                    m["hi"], offset, m["enum"]))
            offset += _WIRE_TYPES[m["wire"]][1]
            if len(fields) == 2:
                offset = HEADER_SIZE
        names = [f.name for f in fields[:2]]
        if names != ["step", "time_ns"]:
            raise TypeError(f"{cls.__name__} must start with step, time_ns (got {names})")
        spec_ = MessageSpec(cls, cls.__name__, type_id, key, direction,
                            inspect.cleandoc(cls.__doc__ or ""), step, tuple(fields))
        for other in _REGISTRY.values():
            if other.type_id == type_id or other.key_suffix == key:
                raise TypeError(f"{cls.__name__} reuses type id or key of {other.name}")
        _REGISTRY[cls] = spec_
        return cls

    return register


def spec(cls_or_msg: Any) -> MessageSpec:
    """The :class:`MessageSpec` of a message class or instance (``KeyError`` if not one)."""
    cls = cls_or_msg if isinstance(cls_or_msg, type) else type(cls_or_msg)
    return _REGISTRY[cls]


def all_specs() -> tuple[MessageSpec, ...]:
    """Every registered message, by type id."""
    return tuple(sorted(_REGISTRY.values(), key=lambda s: s.type_id))


# ---------------------------------------------------------------------------
# Signals shared by several messages: described once here, so the same name
# has the same unit, meaning and range everywhere. Ranges are plausibility
# bounds for conformance checks, not the plant's saturation limits.

_PI = math.pi
_SIGNALS: dict[str, tuple[str, str, float, float]] = {
    # x = [V, alpha, h, theta, q, eta, eta_dot] (SI)
    "airspeed_m_s": ("m/s", "true airspeed V", 0.0, 200.0),
    "alpha_rad": ("rad", "angle of attack alpha", -_PI, _PI),
    "altitude_m": ("m", "altitude h", -1e5, 1e5),
    "theta_rad": ("rad", "pitch angle theta", -_PI, _PI),
    "q_rad_s": ("rad/s", "pitch rate q", -20.0, 20.0),
    "eta_rad": ("rad", "dihedral angle eta", -_PI, _PI),
    "eta_dot_rad_s": ("rad/s", "dihedral rate eta_dot", -20.0, 20.0),
    # dx/dt, as an ideal IMU would measure it
    "d_airspeed_m_s2": ("m/s^2", "dV/dt", -200.0, 200.0),
    "d_alpha_rad_s": ("rad/s", "d alpha/dt", -20.0, 20.0),
    "d_altitude_m_s": ("m/s", "dh/dt (climb rate)", -200.0, 200.0),
    "d_theta_rad_s": ("rad/s", "d theta/dt", -20.0, 20.0),
    "d_q_rad_s2": ("rad/s^2", "dq/dt", -200.0, 200.0),
    "d_eta_rad_s": ("rad/s", "d eta/dt", -20.0, 20.0),
    "d_eta_dot_rad_s2": ("rad/s^2", "d eta_dot/dt", -200.0, 200.0),
    # u = [T, delta_ac, delta_ao, delta_ec, delta_eo] (SI)
    "thrust_n": ("N", "total thrust T", 0.0, 1e4),
    "delta_ac_rad": ("rad", "centre aileron delta_ac", -_PI / 2, _PI / 2),
    "delta_ao_rad": ("rad", "outer ailerons delta_ao (both outer panels)", -_PI / 2, _PI / 2),
    "delta_ec_rad": ("rad", "centre elevator delta_ec", -_PI / 2, _PI / 2),
    "delta_eo_rad": ("rad", "outer elevators delta_eo (both outer panels)", -_PI / 2, _PI / 2),
    # du/dt
    "d_thrust_n_s": ("N/s", "dT/dt", -1e5, 1e5),
    "d_delta_ac_rad_s": ("rad/s", "d delta_ac/dt", -50.0, 50.0),
    "d_delta_ao_rad_s": ("rad/s", "d delta_ao/dt", -50.0, 50.0),
    "d_delta_ec_rad_s": ("rad/s", "d delta_ec/dt", -50.0, 50.0),
    "d_delta_eo_rad_s": ("rad/s", "d delta_eo/dt", -50.0, 50.0),
}

STATE_FIELDS = ("airspeed_m_s", "alpha_rad", "altitude_m", "theta_rad", "q_rad_s", "eta_rad",
                "eta_dot_rad_s")
"""Names of the state x = [V, alpha, h, theta, q, eta, eta_dot] on the bus, in model order."""
STATE_DERIVATIVE_FIELDS = ("d_airspeed_m_s2", "d_alpha_rad_s", "d_altitude_m_s", "d_theta_rad_s",
                           "d_q_rad_s2", "d_eta_rad_s", "d_eta_dot_rad_s2")
"""Names of dx/dt, same order as STATE_FIELDS (bit i of SensorValid covers both)."""
ACTUATOR_FIELDS = ("thrust_n", "delta_ac_rad", "delta_ao_rad", "delta_ec_rad", "delta_eo_rad")
"""Names of u = [T, delta_ac, delta_ao, delta_ec, delta_eo] on the bus, in model order."""
ACTUATOR_RATE_FIELDS = ("d_thrust_n_s", "d_delta_ac_rad_s", "d_delta_ao_rad_s",
                        "d_delta_ec_rad_s", "d_delta_eo_rad_s")
"""Names of du/dt, same order as ACTUATOR_FIELDS."""


def signal_unit(name: str) -> str:
    """The SI unit of the shared signal ``name`` (e.g. ``"m/s"`` for ``airspeed_m_s``)."""
    return _SIGNALS[name][0]


def _sig(name: str, meaning_prefix: str = "") -> Any:
    """A float64 field for the shared signal ``name`` (must equal the attribute name)."""
    unit, meaning, lo, hi = _SIGNALS[name]
    return _wire("f64", unit, meaning_prefix + meaning, lo, hi, signal=name)


@message(type_id=1, key="sensors", direction="plant -> autopilot",
         step="sensor step counter: 0 at start or reset, +1 per sensor period")
class Sensors:
    """Measured signals, one message per sensor period.

    In ``OUTPUT_ONLY`` mode only the airspeed (and its derivative) is valid: the
    other measured signals are NaN and their ``valid_mask`` bits are 0.
    Actuator positions and rates are always valid.
    """

    step: int = _step("")
    time_ns: int = _time_ns()
    measurement_mode: MeasurementMode = u32_enum(MeasurementMode, "what is measured")
    valid_mask: SensorValid = u32_enum(SensorValid, "bit i set: state i and d/dt valid")
    airspeed_m_s: float = _sig("airspeed_m_s")
    alpha_rad: float = _sig("alpha_rad")
    altitude_m: float = _sig("altitude_m")
    theta_rad: float = _sig("theta_rad")
    q_rad_s: float = _sig("q_rad_s")
    eta_rad: float = _sig("eta_rad")
    eta_dot_rad_s: float = _sig("eta_dot_rad_s")
    d_airspeed_m_s2: float = _sig("d_airspeed_m_s2")
    d_alpha_rad_s: float = _sig("d_alpha_rad_s")
    d_altitude_m_s: float = _sig("d_altitude_m_s")
    d_theta_rad_s: float = _sig("d_theta_rad_s")
    d_q_rad_s2: float = _sig("d_q_rad_s2")
    d_eta_rad_s: float = _sig("d_eta_rad_s")
    d_eta_dot_rad_s2: float = _sig("d_eta_dot_rad_s2")
    thrust_n: float = _sig("thrust_n", "actuator position: ")
    delta_ac_rad: float = _sig("delta_ac_rad", "actuator position: ")
    delta_ao_rad: float = _sig("delta_ao_rad", "actuator position: ")
    delta_ec_rad: float = _sig("delta_ec_rad", "actuator position: ")
    delta_eo_rad: float = _sig("delta_eo_rad", "actuator position: ")
    d_thrust_n_s: float = _sig("d_thrust_n_s", "actuator rate: ")
    d_delta_ac_rad_s: float = _sig("d_delta_ac_rad_s", "actuator rate: ")
    d_delta_ao_rad_s: float = _sig("d_delta_ao_rad_s", "actuator rate: ")
    d_delta_ec_rad_s: float = _sig("d_delta_ec_rad_s", "actuator rate: ")
    d_delta_eo_rad_s: float = _sig("d_delta_eo_rad_s", "actuator rate: ")


@message(type_id=2, key="actuator_cmd", direction="autopilot -> plant",
         step="the Sensors step this command answers (echo)")
class ActuatorCommand:
    """Commanded actuator positions, sent in answer to one ``Sensors`` message.

    ``time_ns`` echoes the answered ``Sensors.time_ns``. Non-finite commands are
    rejected by the plant (it holds its previous command).
    """

    step: int = _step("")
    time_ns: int = _time_ns()
    thrust_n: float = _sig("thrust_n", "commanded ")
    delta_ac_rad: float = _sig("delta_ac_rad", "commanded ")
    delta_ao_rad: float = _sig("delta_ao_rad", "commanded ")
    delta_ec_rad: float = _sig("delta_ec_rad", "commanded ")
    delta_eo_rad: float = _sig("delta_eo_rad", "commanded ")


@message(type_id=3, key="plant_status", direction="plant -> anyone",
         step="the plant's current sensor step")
class PlantStatus:
    """The plant's configuration and health, published at about 2 Hz and on change."""

    step: int = _step("")
    time_ns: int = _time_ns()
    sync_mode: SyncMode = u32_enum(SyncMode, "lockstep or real time")
    model: PlantModel = u32_enum(PlantModel, "nonlinear or linearised dynamics")
    watchdog: WatchdogState = u32_enum(WatchdogState, "actuator command watchdog")
    paused: int = _wire("u32", "-", "1 while paused, else 0", 0, 1)
    eta0_rad: float = f64("rad", "trim dihedral eta0 the airframe is set for (moves with SET_ETA)",
                          -_PI, _PI)
    speed_factor: float = f64("-", "sim time / wall time in real time (ignored in lockstep)",
                              0.0, 1e3)
    sensor_period_ns: int = _wire("u64", "ns", "simulation time between Sensors", 1, 2**63 - 1)
    commands_applied: int = u64("-", "commands applied since start")
    commands_dropped: int = u64("-", "payloads rejected by the decoder since start")
    commands_late: int = u64("-", "commands for a past step (ignored) since start")
    command_timeouts: int = u64("-", "lockstep waits or watchdog trips since start")


@message(type_id=4, key="ground_truth", direction="plant -> test tools",
         step="the Sensors step with the same time")
class GroundTruth:
    """The plant's true state, kept apart from the sensors (no noise, always full).

    Controllers must not subscribe to it; it exists for tests, plots and HIL tools.
    """

    step: int = _step("")
    time_ns: int = _time_ns()
    airspeed_m_s: float = _sig("airspeed_m_s", "true ")
    alpha_rad: float = _sig("alpha_rad", "true ")
    altitude_m: float = _sig("altitude_m", "true ")
    theta_rad: float = _sig("theta_rad", "true ")
    q_rad_s: float = _sig("q_rad_s", "true ")
    eta_rad: float = _sig("eta_rad", "true ")
    eta_dot_rad_s: float = _sig("eta_dot_rad_s", "true ")
    d_airspeed_m_s2: float = _sig("d_airspeed_m_s2", "true ")
    d_alpha_rad_s: float = _sig("d_alpha_rad_s", "true ")
    d_altitude_m_s: float = _sig("d_altitude_m_s", "true ")
    d_theta_rad_s: float = _sig("d_theta_rad_s", "true ")
    d_q_rad_s2: float = _sig("d_q_rad_s2", "true ")
    d_eta_rad_s: float = _sig("d_eta_rad_s", "true ")
    d_eta_dot_rad_s2: float = _sig("d_eta_dot_rad_s2", "true ")
    thrust_n: float = _sig("thrust_n", "true actuator position: ")
    delta_ac_rad: float = _sig("delta_ac_rad", "true actuator position: ")
    delta_ao_rad: float = _sig("delta_ao_rad", "true actuator position: ")
    delta_ec_rad: float = _sig("delta_ec_rad", "true actuator position: ")
    delta_eo_rad: float = _sig("delta_eo_rad", "true actuator position: ")


@message(type_id=5, key="sim_control", direction="anyone -> plant",
         step="request sequence number chosen by the sender (echoed in logs)")
class SimControl:
    """A simulation request to the plant; fields unused by ``action`` should be NaN."""

    step: int = _step("")
    time_ns: int = _time_ns()
    action: SimAction = u32_enum(SimAction, "what to do")
    reserved: int = _wire("u32", "-", "0 (keeps the floats 8-byte aligned)", 0, 0)
    eta_rad: float = f64("rad", "RESET_TO_TRIM, SET_ETA: trim dihedral eta0", -_PI, _PI)
    speed_factor: float = f64("-", "SET_SPEED: sim time / wall time", 0.0, 1e3)


class SensorSetId(enum.IntEnum):
    """``SimSensors.sensor_set``: the plant's named sensor sets (``plant_sim.sensors``)."""

    IDEAL = 0
    TYPICAL = 1


@message(type_id=8, key="sim_sensors", direction="anyone -> plant",
         step="request sequence number chosen by the sender (echoed in logs)")
class SimSensors:
    """Fly the simulated plant on another sensor set from now on (``plant_sim.sensors``)."""

    step: int = _step("")
    time_ns: int = _time_ns()
    sensor_set: SensorSetId = u32_enum(SensorSetId, "the named set")
    reserved: int = _wire("u32", "-", "0 (keeps the floats 8-byte aligned)", 0, 0)
    scale: float = f64("-", "multiplies every noise std and bias", 0.0, 100.0)


@message(type_id=6, key="autopilot_status", direction="autopilot -> anyone",
         step="the last Sensors step the autopilot answered")
class AutopilotStatus:
    """The autopilot's mode and learning state, for HIL and test tools (about 2 Hz)."""

    step: int = _step("")
    time_ns: int = _time_ns()
    mode: AutopilotMode = u32_enum(AutopilotMode, "mode machine state")
    learning_phase: LearningPhase = u32_enum(LearningPhase, "learning episode phase")
    airspeed_setpoint_m_s: float = f64("m/s", "airspeed setpoint", 0.0, 200.0)
    gain_updates: int = u64("-", "learned gains applied since start")


BURST_MAX_SAMPLES = 8
"""Room for this many sub-samples in a ``SensorBurst`` (the plant sends its physics steps)."""
BURST_SIGNALS = ("airspeed_m_s",) + STATE_DERIVATIVE_FIELDS
"""Signals of each ``SensorBurst`` sub-sample, in this order."""


def burst_field(j: int, signal: str) -> str:
    """Name of ``signal`` in sub-sample ``j`` of a ``SensorBurst`` (e.g. ``s0_airspeed_m_s``)."""
    return f"s{j}_{signal}"


def _burst_namespace() -> dict:
    """Class body of ``SensorBurst``: header, counts, then BURST_MAX_SAMPLES x BURST_SIGNALS."""
    ns: dict = {
        "__doc__": (
            "Sub-samples of the sensor period that just ended, at the plant's physics step.\n\n"
            "Published just before the ``Sensors`` message of the same step. Sub-sample j of\n"
            "``n_samples`` is taken at ``time_ns - (n_samples - 1 - j) * sample_period_ns``, so\n"
            "the last one coincides with ``Sensors``; unused slots are NaN. An autopilot that\n"
            "integrates data over the control period (the IRL learner) uses them: within one\n"
            "command period the actuator rate is constant and the signals are smooth, so a\n"
            "rule over these points is exact to high order. Output-only mode: only\n"
            "the airspeed and its derivative are valid (as in ``Sensors``), the other\n"
            "derivatives are NaN.\n\n"
            "The simulated plant publishes bursts only while somebody subscribes to them; the\n"
            "autopilot subscribes while it needs them (Algorithm 2 and the state-variable\n"
            "filters all the time, Algorithm 1 for a learning run). A device that always\n"
            "publishes them is fine; one that never does is flown on the step ends."),
        "__annotations__": {},
        "__module__": __name__,
    }
    ann = ns["__annotations__"]

    def add(name: str, typ: type, value: Any) -> None:
        ann[name] = typ
        ns[name] = value

    add("step", int, _step(""))
    add("time_ns", int, _time_ns())
    add("n_samples", int, _wire("u32", "-", "sub-samples in use", 0, BURST_MAX_SAMPLES))
    add("sample_period_ns", int, _wire("u32", "ns", "time between sub-samples", 0, 2**32 - 1))
    for j in range(BURST_MAX_SAMPLES):
        for sig in BURST_SIGNALS:
            unit, meaning, lo, hi = _SIGNALS[sig]
            add(burst_field(j, sig), float,
                _wire("f64", unit, f"sub-sample {j}: {meaning}", lo, hi))
    return ns


SensorBurst = message(type_id=7, key="sensor_burst", direction="plant -> autopilot",
                      step="the Sensors step whose period these sub-samples cover")(
    type("SensorBurst", (), _burst_namespace()))
