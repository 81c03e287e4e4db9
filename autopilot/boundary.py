"""The autopilot's unit boundary: SI bus messages <-> imperial control signals.

The learning and control code works in the design model's units (ft/s, rad)
so that learned gains compare directly with the model-based LQR-PI gain of
``plant_sim``'s linearization. Nothing else in the autopilot converts units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from hfa_bus import (
    ActuatorCommand,
    FloatView,
    SensorBurst,
    Sensors,
    SensorValid,
    encode_floats,
)
from hfa_bus.messages import (
    ACTUATOR_FIELDS,
    ACTUATOR_RATE_FIELDS,
    BURST_MAX_SAMPLES,
    NO_DERIVATIVE_SHIFT,
    STATE_DERIVATIVE_FIELDS,
    STATE_FIELDS,
    burst_field,
    signal_unit,
)
from hfa_bus.units import LBF_TO_N, M_TO_FT

_STATE_FROM_SI = np.array([M_TO_FT, 1.0, M_TO_FT, 1.0, 1.0, 1.0, 1.0])
_INPUT_FROM_SI = np.array([1.0 / LBF_TO_N, 1.0, 1.0, 1.0, 1.0])
_SENSORS_FROM_SI = np.concatenate([_STATE_FROM_SI, _STATE_FROM_SI, _INPUT_FROM_SI,
                                   _INPUT_FROM_SI])


def state_in_si(i: int, value: float, derivative: bool = False) -> tuple[float, str]:
    """State ``i``'s imperial ``value`` (or its derivative's) in SI, and the bus's unit."""
    field = (STATE_DERIVATIVE_FIELDS if derivative else STATE_FIELDS)[i]
    return float(value) / _STATE_FROM_SI[i], signal_unit(field)


LEARNER_STATE_IDX = (0, 1, 2, 3, 4, 5, 6)
"""x_c = [V, alpha, h, theta, q, eta, eta_dot] within the 7-state vector: the paper's x_p
with the altitude kept (``autopilot.core``)."""
DESIGN_INPUT_IDX = (2, 3)
"""u_p = [delta_ao, delta_ec] within the 5 inputs."""


@dataclass(frozen=True)
class Measurement:
    """One sensor sample in imperial units.

    ``x`` and ``x_dot`` are the 7-state vector and derivative (NaN where not
    measured), ``u`` and ``u_rate`` the actuator positions and rates.
    """

    step: int
    time_ns: int
    full_state: bool
    x: np.ndarray
    x_dot: np.ndarray
    u: np.ndarray
    u_rate: np.ndarray
    missing_derivatives: int = 0
    """Bit i set: the sensors do not measure the derivative of state i (NaN in ``x_dot``;
    ``SensorValid.NO_D_*``): the learner estimates it."""

    @property
    def t_s(self) -> float:
        return self.time_ns * 1e-9

    @property
    def airspeed_ft_s(self) -> float:
        return float(self.x[0])

    @cached_property
    def usable(self) -> bool:
        """Airspeed and actuators finite (and the full state when it claims to be full)."""
        if self.full_state:
            xd = self.x_dot if not self.missing_derivatives else self.x_dot[
                [i for i in range(7) if not self.missing_derivatives >> i & 1]]
            return bool(np.isfinite(np.concatenate((self.x, xd, self.u, self.u_rate))).all())
        return bool(math.isfinite(self.x[0]) and math.isfinite(self.x_dot[0])
                    and np.isfinite(np.concatenate((self.u, self.u_rate))).all())



def measurement_from_sensors(msg: Sensors) -> Measurement:
    """Convert a ``Sensors`` message (SI) to a ``Measurement`` (imperial)."""
    f = np.array([getattr(msg, name) for name in _SENSOR_FLOATS], dtype=float)
    return _measurement(msg.step, msg.time_ns, int(msg.valid_mask), f)


def measurement_from_view(view: FloatView) -> Measurement:
    """``measurement_from_sensors`` for a ``Sensors`` payload decoded by
    ``decode_floats`` (the service's per-step path: no message object)."""
    return _measurement(view.header.step, view.header.time_ns, int(view.head[1]),
                        view.floats)


def _measurement(step: int, time_ns: int, mask: int, f: np.ndarray) -> Measurement:
    g = f * _SENSORS_FROM_SI  # one multiply, then views (this runs every control step)
    x, xd, u, ur = g[0:7], g[7:14], g[14:19], g[19:24]
    full = (mask & 0x7F) == 0x7F
    missing = (mask >> NO_DERIVATIVE_SHIFT) & 0x7F
    if not full:
        invalid = [i for i in range(7) if not mask & (1 << i)]
        x[invalid] = np.nan
        xd[invalid] = np.nan
    if missing:
        xd[[i for i in range(7) if missing >> i & 1]] = np.nan
    m = Measurement(step, time_ns, full, x, xd, u, ur, missing)
    if full and not missing:  # ``usable`` from the one array (it is read every control step)
        m.__dict__["usable"] = bool(np.isfinite(g).all())
    return m


def command_message(step: int, time_ns: int, u) -> ActuatorCommand:
    """An ``ActuatorCommand`` (SI) answering sensor ``step`` from imperial inputs ``u``."""
    us = np.asarray(u, dtype=float) / _INPUT_FROM_SI
    return ActuatorCommand(step, time_ns, *map(float, us))


def command_payload(step: int, time_ns: int, u) -> bytes:
    """The wire bytes of ``command_message(...)`` (the per-step path)."""
    return encode_floats(ActuatorCommand, step, time_ns, (),
                         np.asarray(u, dtype=float) / _INPUT_FROM_SI)



__all__ = ["Measurement", "measurement_from_sensors", "measurement_from_view", "command_message",
           "command_payload", "LEARNER_STATE_IDX", "DESIGN_INPUT_IDX", "SensorValid"]


@dataclass(frozen=True)
class Burst:
    """The sub-samples of one sensor period (``SensorBurst``) in imperial units.

    ``airspeed_ft_s`` (n,) and ``x_dot`` (n, 7); sample j is at
    ``t - (n - 1 - j) h_sub_s`` with the last at the ``Sensors`` time.
    """

    step: int
    h_sub_s: float
    airspeed_ft_s: np.ndarray
    x_dot: np.ndarray

    def matches(self, m: Measurement) -> bool:
        """The sub-samples belong to ``m``'s step and are usable for its mode (V and V'
        always; every measured derivative in full-state mode)."""
        if self.step != m.step or len(self.airspeed_ft_s) == 0:
            return False
        if m.full_state:
            xd = self.x_dot if not m.missing_derivatives else self.x_dot[
                :, [i for i in range(7) if not m.missing_derivatives >> i & 1]]
            return bool(np.isfinite(self.airspeed_ft_s).all() and np.isfinite(xd).all())
        return bool(np.isfinite(self.airspeed_ft_s).all() and np.isfinite(self.x_dot[:, 0]).all())


_BURST_NAMES = tuple(burst_field(j, f) for j in range(BURST_MAX_SAMPLES)
                     for f in ("airspeed_m_s", *STATE_DERIVATIVE_FIELDS))
_BURST_WIDTH = 1 + len(STATE_DERIVATIVE_FIELDS)
_SENSOR_FLOATS = (*STATE_FIELDS, *STATE_DERIVATIVE_FIELDS, *ACTUATOR_FIELDS,
                  *ACTUATOR_RATE_FIELDS)
"""The float64 fields of ``Sensors`` in wire order (the trailing run ``decode_floats`` gives)."""


def burst_from_message(msg: SensorBurst) -> Burst:
    """Convert a ``SensorBurst`` (SI) to a ``Burst`` (imperial)."""
    n = min(int(msg.n_samples), BURST_MAX_SAMPLES)
    flat = np.array([getattr(msg, name) for name in _BURST_NAMES[:n * _BURST_WIDTH]],
                    dtype=float)
    return _burst(msg.step, msg.sample_period_ns, n, flat)


def burst_from_view(view: FloatView) -> Burst:
    """``burst_from_message`` for a payload decoded by ``decode_floats`` (per-step path)."""
    n = min(int(view.head[0]), BURST_MAX_SAMPLES)
    return _burst(view.header.step, view.head[1], n, view.floats[:n * _BURST_WIDTH])


def _burst(step: int, sample_period_ns: int, n: int, flat: np.ndarray) -> Burst:
    flat = flat.reshape(n, _BURST_WIDTH)
    return Burst(step, sample_period_ns * 1e-9, flat[:, 0] * M_TO_FT,
                 flat[:, 1:] * _STATE_FROM_SI)
