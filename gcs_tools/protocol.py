"""MAVLink names and numbers the tools use, defined once.

The codec is pymavlink's generated ``ardupilotmega`` dialect (a superset of common). The
HFA-specific part is only a naming convention on standard messages: NAMED_VALUE_FLOAT names,
the learning status numbering and the learned-gain parameter names. Against another autopilot
those values are simply absent and the tools show ``-``.
"""

from __future__ import annotations

import math
import struct

from pymavlink.dialects.v20 import ardupilotmega as mavlink

M_PER_FT = 0.3048  # exact, by definition of the international foot

# Our identity as a ground station.
GCS_COMPONENT = mavlink.MAV_COMP_ID_MISSIONPLANNER  # 190, what pymavlink scripts use

CMD_LEARN = mavlink.MAV_CMD_USER_1  # 31010: the long-running learn (IN_PROGRESS acks)

# ArduPlane custom_mode numbers (ArduPlane's mode.h); names as MAVProxy and QGC show them.
ARDUPLANE_MODES: dict[str, int] = {
    "MANUAL": 0, "CIRCLE": 1, "STABILIZE": 2, "TRAINING": 3, "ACRO": 4, "FBWA": 5, "FBWB": 6,
    "CRUISE": 7, "AUTOTUNE": 8, "AUTO": 10, "RTL": 11, "LOITER": 12, "TAKEOFF": 13,
    "AVOID_ADSB": 14, "GUIDED": 15, "QSTABILIZE": 17, "QHOVER": 18, "QLOITER": 19, "QLAND": 20,
    "QRTL": 21, "QAUTOTUNE": 22, "QACRO": 23, "THERMAL": 24, "LOITER2QLAND": 25,
}
ARDUPLANE_MODE_NAMES = {n: name for name, n in ARDUPLANE_MODES.items()}

# NAMED_VALUE_FLOAT names the HFA autopilot streams (<= 10 characters each).
NV_SETPOINT = "AS_SP"  # airspeed setpoint, m/s
NV_TRACKING_ERROR = "AS_ERR"  # setpoint - airspeed, m/s
NV_LEARN_PROGRESS = "LRN_PROG"  # 0..1
NV_LEARN_PHASE = "LRN_PHASE"  # LEARN_PHASES numbering
NV_GAIN_VALID = "K_VALID"

# Learning phase numbers (the IRL_STATUS parameter and the LRN_PHASE named value).
LEARN_PHASES = {0: "idle", 1: "waiting-steady", 2: "exciting", 3: "solving", 4: "applied",
                5: "rejected"}
PHASE_APPLIED = 4
PHASE_REJECTED = 5
ACTIVE_PHASES = frozenset({1, 2, 3})

# Learned gain K (2 inputs x 8 augmented states: the altitude is kept, its entry is the
# climb rate h') and its diagnostics, as parameters.
GAIN_ROWS = ("delta_ao", "delta_ec")
GAIN_COLS = ("V", "alpha", "h", "theta", "q", "eta", "eta_dot", "e_I")
PARAM_STATUS = "IRL_STATUS"
PARAM_ITERS = "IRL_ITERS"
PARAM_ERR = "IRL_ERR"
PARAM_K_VALID = "IRL_K_VALID"
DIAGNOSTIC_PARAMS = (PARAM_STATUS, PARAM_ITERS, PARAM_ERR, PARAM_K_VALID)


def gain_param(row: int, col: int) -> str:
    """Parameter name of learned gain entry K[row, col]."""
    return f"IRL_K{row}_{col}"


GAIN_PARAMS = tuple(gain_param(r, c) for r in range(len(GAIN_ROWS))
                    for c in range(len(GAIN_COLS)))


def ft_s_from_m_s(v_m_s: float) -> float:
    return v_m_s / M_PER_FT


def m_s_from_ft_s(v_ft_s: float) -> float:
    return v_ft_s * M_PER_FT


def result_name(result: int) -> str:
    """``MAV_RESULT_DENIED`` -> ``DENIED``; unknown numbers as ``RESULT_<n>``."""
    entry = mavlink.enums["MAV_RESULT"].get(result)
    if entry is None or entry.name.endswith("ENUM_END"):
        return f"RESULT_{result}"
    return entry.name.removeprefix("MAV_RESULT_")


def mode_name(autopilot: int, custom_mode: int) -> str:
    """The flight mode as a GCS shows it: ArduPlane names for ArduPilot, else a number."""
    if autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return ARDUPLANE_MODE_NAMES.get(custom_mode, f"MODE_{custom_mode}")
    return f"custom {custom_mode}"


def phase_name(phase: float | None) -> str:
    if phase is None or not math.isfinite(phase):
        return "-"
    return LEARN_PHASES.get(int(round(phase)), f"phase {phase:g}")


def text_of(field: bytes | str) -> str:
    """A fixed-size MAVLink char field as text (pymavlink gives str or NUL-padded bytes)."""
    if isinstance(field, bytes):
        field = field.decode("ascii", "replace")
    return field.split("\x00", 1)[0]


# --- parameter value encoding ----------------------------------------------------------------
_INT_TYPES = {mavlink.MAV_PARAM_TYPE_UINT8: "<B", mavlink.MAV_PARAM_TYPE_INT8: "<b",
              mavlink.MAV_PARAM_TYPE_UINT16: "<H", mavlink.MAV_PARAM_TYPE_INT16: "<h",
              mavlink.MAV_PARAM_TYPE_UINT32: "<I", mavlink.MAV_PARAM_TYPE_INT32: "<i"}


def c_cast_encoding(autopilot: int) -> bool:
    """ArduPilot sends parameter values C-cast to float; PX4 and others copy the bytes."""
    return autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA


def is_integer_type(param_type: int) -> bool:
    return param_type in _INT_TYPES


def decode_param(wire_value: float, param_type: int, c_cast: bool) -> float | int:
    """The parameter's value from PARAM_VALUE.param_value (a float32 on the wire)."""
    if param_type not in _INT_TYPES:
        return float(wire_value)
    if c_cast:
        return int(round(wire_value)) if math.isfinite(wire_value) else 0
    raw = struct.pack("<f", wire_value)
    fmt = _INT_TYPES[param_type]
    return struct.unpack(fmt, raw[:struct.calcsize(fmt)])[0]


def encode_param(value: float, param_type: int, c_cast: bool) -> float:
    """PARAM_SET.param_value for ``value`` (inverse of :func:`decode_param`)."""
    if param_type not in _INT_TYPES or c_cast:
        return float(value)
    fmt = _INT_TYPES[param_type]
    raw = struct.pack(fmt, int(round(value))).ljust(4, b"\x00")
    return struct.unpack("<f", raw)[0]


def float32(value: float) -> float:
    """``value`` rounded to float32, as it travels in PARAM_SET / PARAM_VALUE."""
    return struct.unpack("<f", struct.pack("<f", value))[0]
