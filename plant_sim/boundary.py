"""The plant's unit boundary: imperial model values <-> SI bus messages.

State x = [V ft/s, alpha, h ft, theta, q, eta, eta_dot] becomes
[V m/s, alpha, h m, theta, q, eta, eta_dot] (angles stay rad); input
u = [T lbf, deltas rad] becomes [T N, deltas rad]. Nothing else in plant_sim
converts units.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hfa_bus import (
    FULL_STATE_VALID,
    OUTPUT_ONLY_VALID,
    ActuatorCommand,
    GroundTruth,
    MeasurementMode,
    SensorBurst,
    Sensors,
    SensorValid,
    encode_floats,
)
from hfa_bus.messages import ACTUATOR_FIELDS, BURST_MAX_SAMPLES, STATE_DERIVATIVE_FIELDS
from hfa_bus.units import FT_TO_M, LBF_TO_N

STATE_TO_SI = np.array([FT_TO_M, 1.0, FT_TO_M, 1.0, 1.0, 1.0, 1.0])
"""Elementwise factor from the imperial state (and its derivative) to SI."""
INPUT_TO_SI = np.array([LBF_TO_N, 1.0, 1.0, 1.0, 1.0])
"""Elementwise factor from the imperial input (and its rate) to SI."""


@njit(cache=True)
def _fill_sensors(f, x, x_dot, u, u_rate, state_si, input_si, output_only):
    for i in range(7):
        f[i] = x[i] * state_si[i]
        f[7 + i] = x_dot[i] * state_si[i]
    if output_only:
        for i in range(1, 7):
            f[i] = np.nan
            f[7 + i] = np.nan
    for i in range(5):
        f[14 + i] = u[i] * input_si[i]
        f[19 + i] = u_rate[i] * input_si[i]


def sensors_fields(mode: MeasurementMode, x, x_dot, u, u_rate,
                   no_derivative: int = 0) -> tuple[tuple, np.ndarray]:
    """``(leading fields, float64 fields)`` of a ``Sensors`` message from imperial signals;
    output-only mode sends NaN but V and V'. ``no_derivative``: the ``SensorValid.NO_D_*``
    bits of derivatives the sensor set does not measure (sent as NaN). (Compiled: it runs
    every sensor period.)"""
    f = np.empty(24)
    output_only = mode is MeasurementMode.OUTPUT_ONLY
    _fill_sensors(f, np.asarray(x, dtype=np.float64), np.asarray(x_dot, dtype=np.float64),
                  np.asarray(u, dtype=np.float64), np.asarray(u_rate, dtype=np.float64),
                  STATE_TO_SI, INPUT_TO_SI, output_only)
    valid = (OUTPUT_ONLY_VALID | (no_derivative & SensorValid.NO_D_AIRSPEED) if output_only
             else FULL_STATE_VALID | no_derivative)
    return (mode, valid), f


def sensors_message(step: int, time_ns: int, mode: MeasurementMode, x, x_dot, u, u_rate,
                    no_derivative: int = 0) -> Sensors:
    """A ``Sensors`` message from imperial signals; output-only mode sends NaN but V, V'."""
    head, f = sensors_fields(mode, x, x_dot, u, u_rate, no_derivative)
    return Sensors(step, time_ns, *head, *f.tolist())


def sensors_payload(step: int, time_ns: int, mode: MeasurementMode, x, x_dot, u, u_rate,
                    no_derivative: int = 0) -> bytes:
    """The wire bytes of ``sensors_message(...)`` (the per-step path: no message object)."""
    head, f = sensors_fields(mode, x, x_dot, u, u_rate, no_derivative)
    return encode_floats(Sensors, step, time_ns, (int(head[0]), int(head[1])), f)


def ground_truth_fields(x, x_dot, u) -> np.ndarray:
    """The float64 fields of a ``GroundTruth`` message (full, noiseless state; SI)."""
    f = np.empty(19)
    f[0:7] = x
    f[7:14] = x_dot
    f[0:7] *= STATE_TO_SI
    f[7:14] *= STATE_TO_SI
    f[14:19] = u
    f[14:19] *= INPUT_TO_SI
    return f


def ground_truth_message(step: int, time_ns: int, x, x_dot, u) -> GroundTruth:
    """A ``GroundTruth`` message (always the full, noiseless state) from imperial signals."""
    return GroundTruth(step, time_ns, *ground_truth_fields(x, x_dot, u).tolist())


def ground_truth_payload(step: int, time_ns: int, x, x_dot, u) -> bytes:
    """The wire bytes of ``ground_truth_message(...)``."""
    return encode_floats(GroundTruth, step, time_ns, (), ground_truth_fields(x, x_dot, u))


def command_to_imperial(cmd: ActuatorCommand) -> np.ndarray:
    """The commanded input u (imperial) of an ``ActuatorCommand``."""
    return np.array([getattr(cmd, f) for f in ACTUATOR_FIELDS]) / INPUT_TO_SI


def command_floats_to_imperial(floats) -> np.ndarray:
    """``command_to_imperial`` for the float64 fields of a command payload (``decode_floats``:
    the fields are ACTUATOR_FIELDS in order)."""
    return np.asarray(floats, dtype=float) / INPUT_TO_SI



@njit(cache=True)
def _fill_burst(slots, rows, state_si, output_only):
    width = slots.shape[1]
    for j in range(slots.shape[0]):
        for k in range(width):
            slots[j, k] = np.nan
    for j in range(rows.shape[0]):
        slots[j, 0] = rows[j, 0] * state_si[0]
        if output_only:
            slots[j, 1] = rows[j, 7] * state_si[0]
        else:
            for k in range(7):
                slots[j, 1 + k] = rows[j, 7 + k] * state_si[k]


def burst_fields(mode: MeasurementMode, substeps: np.ndarray) -> tuple[int, np.ndarray]:
    """``(n_samples, float64 fields)`` of a ``SensorBurst`` from the physics sub-steps (rows
    [x (7), x_dot (7)], imperial). Output-only mode keeps the airspeed and its derivative (as
    ``Sensors`` does) and sends NaN for the other derivatives; unused slots are NaN.
    (Compiled: it runs every sensor period.)"""
    n = min(len(substeps), BURST_MAX_SAMPLES)
    slots = np.empty((BURST_MAX_SAMPLES, 1 + len(STATE_DERIVATIVE_FIELDS)))
    rows = np.ascontiguousarray(substeps[len(substeps) - n:], dtype=np.float64).reshape(n, 14)
    _fill_burst(slots, rows, STATE_TO_SI, mode is MeasurementMode.OUTPUT_ONLY)
    return n, slots.ravel()


def burst_message(step: int, time_ns: int, mode: MeasurementMode, substeps: np.ndarray,
                  sample_period_ns: int) -> SensorBurst:
    """A ``SensorBurst`` from the physics sub-steps (see ``burst_fields``)."""
    n, f = burst_fields(mode, substeps)
    return SensorBurst(step, time_ns, n, sample_period_ns, *f.tolist())


def burst_payload(step: int, time_ns: int, mode: MeasurementMode, substeps: np.ndarray,
                  sample_period_ns: int) -> bytes:
    """The wire bytes of ``burst_message(...)`` (the per-step path: no message object)."""
    n, f = burst_fields(mode, substeps)
    return encode_floats(SensorBurst, step, time_ns, (n, int(sample_period_ns)), f)
