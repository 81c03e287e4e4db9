"""The autopilot's unit boundary: SI bus messages <-> imperial control signals.

The learning and control code works in the design model's units (ft/s, rad)
so that learned gains compare directly with the model-based LQR-PI gain of
``plant_sim``'s linearization. Nothing else in the autopilot converts units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hfa_bus import ActuatorCommand, SensorBurst, Sensors, SensorValid
from hfa_bus.messages import (
    ACTUATOR_FIELDS,
    ACTUATOR_RATE_FIELDS,
    STATE_DERIVATIVE_FIELDS,
    STATE_FIELDS,
    burst_field,
)
from hfa_bus.units import FT_TO_M, LBF_TO_N, M_TO_FT

_STATE_FROM_SI = np.array([M_TO_FT, 1.0, M_TO_FT, 1.0, 1.0, 1.0, 1.0])
_INPUT_FROM_SI = np.array([1.0 / LBF_TO_N, 1.0, 1.0, 1.0, 1.0])
DESIGN_STATE_IDX = (0, 1, 3, 4, 5, 6)
"""x_p = [V, alpha, theta, q, eta, eta_dot] within the 7-state vector (h dropped)."""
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

    @property
    def t_s(self) -> float:
        return self.time_ns * 1e-9

    @property
    def airspeed_ft_s(self) -> float:
        return float(self.x[0])

    @property
    def x_p(self) -> np.ndarray:
        return self.x[list(DESIGN_STATE_IDX)]

    @property
    def x_p_dot(self) -> np.ndarray:
        return self.x_dot[list(DESIGN_STATE_IDX)]

    def is_usable(self) -> bool:
        """Airspeed and actuators finite (and the full state when it claims to be full)."""
        core = [self.x[0], self.x_dot[0], *self.u, *self.u_rate]
        if not all(math.isfinite(v) for v in core):
            return False
        if self.full_state:
            return bool(np.all(np.isfinite(self.x)) and np.all(np.isfinite(self.x_dot)))
        return True


def measurement_from_sensors(msg: Sensors) -> Measurement:
    """Convert a ``Sensors`` message (SI) to a ``Measurement`` (imperial)."""
    x = np.array([getattr(msg, f) for f in STATE_FIELDS]) * _STATE_FROM_SI
    xd = np.array([getattr(msg, f) for f in STATE_DERIVATIVE_FIELDS]) * _STATE_FROM_SI
    u = np.array([getattr(msg, f) for f in ACTUATOR_FIELDS]) * _INPUT_FROM_SI
    ur = np.array([getattr(msg, f) for f in ACTUATOR_RATE_FIELDS]) * _INPUT_FROM_SI
    full = (int(msg.valid_mask) & 0x7F) == 0x7F
    if not full:
        mask = int(msg.valid_mask)
        for i in range(7):
            if not mask & (1 << i):
                x[i] = np.nan
                xd[i] = np.nan
    return Measurement(msg.step, msg.time_ns, full, x, xd, u, ur)


def command_message(step: int, time_ns: int, u) -> ActuatorCommand:
    """An ``ActuatorCommand`` (SI) answering sensor ``step`` from imperial inputs ``u``."""
    us = np.asarray(u, dtype=float) / _INPUT_FROM_SI
    return ActuatorCommand(step, time_ns, *map(float, us))


def ft_s_to_m_s(v_ft_s: float) -> float:
    return v_ft_s * FT_TO_M


def m_s_to_ft_s(v_m_s: float) -> float:
    return v_m_s * M_TO_FT


__all__ = ["Measurement", "measurement_from_sensors", "command_message", "ft_s_to_m_s",
           "m_s_to_ft_s", "DESIGN_STATE_IDX", "DESIGN_INPUT_IDX", "SensorValid"]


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

    def samples_for(self, m: Measurement) -> list[tuple[float, np.ndarray]] | None:
        """[(V_j, x_dot_j)] for the step of ``m``, or None if they do not belong to it."""
        n = len(self.airspeed_ft_s)
        if self.step != m.step or n == 0 or not np.all(np.isfinite(self.airspeed_ft_s)):
            return None
        if m.full_state and not np.all(np.isfinite(self.x_dot)):
            return None
        return [(float(self.airspeed_ft_s[j]), self.x_dot[j]) for j in range(n)]


def burst_from_message(msg: SensorBurst) -> Burst:
    """Convert a ``SensorBurst`` (SI) to a ``Burst`` (imperial)."""
    n = int(msg.n_samples)
    v = np.array([getattr(msg, burst_field(j, "airspeed_m_s")) for j in range(n)]) * M_TO_FT
    xd = np.array([[getattr(msg, burst_field(j, f)) for f in STATE_DERIVATIVE_FIELDS]
                   for j in range(n)]).reshape(n, 7) * _STATE_FROM_SI
    return Burst(msg.step, msg.sample_period_ns * 1e-9, v, xd)
