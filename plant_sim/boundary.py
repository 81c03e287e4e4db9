"""The plant's unit boundary: imperial model values <-> SI bus messages.

State x = [V ft/s, alpha, h ft, theta, q, eta, eta_dot] becomes
[V m/s, alpha, h m, theta, q, eta, eta_dot] (angles stay rad); input
u = [T lbf, deltas rad] becomes [T N, deltas rad]. Nothing else in plant_sim
converts units.
"""

from __future__ import annotations

import numpy as np

from hfa_bus import (
    FULL_STATE_VALID,
    OUTPUT_ONLY_VALID,
    ActuatorCommand,
    GroundTruth,
    MeasurementMode,
    SensorBurst,
    Sensors,
)
from hfa_bus.messages import ACTUATOR_FIELDS, BURST_MAX_SAMPLES, STATE_DERIVATIVE_FIELDS
from hfa_bus.units import FT_TO_M, LBF_TO_N

STATE_TO_SI = np.array([FT_TO_M, 1.0, FT_TO_M, 1.0, 1.0, 1.0, 1.0])
"""Elementwise factor from the imperial state (and its derivative) to SI."""
INPUT_TO_SI = np.array([LBF_TO_N, 1.0, 1.0, 1.0, 1.0])
"""Elementwise factor from the imperial input (and its rate) to SI."""


def sensors_message(step: int, time_ns: int, mode: MeasurementMode, x, x_dot, u, u_rate
                    ) -> Sensors:
    """A ``Sensors`` message from imperial signals; output-only mode sends NaN but V."""
    xs = np.asarray(x, dtype=float) * STATE_TO_SI
    xd = np.asarray(x_dot, dtype=float) * STATE_TO_SI
    if mode is MeasurementMode.OUTPUT_ONLY:
        xs[1:] = np.nan
        xd[1:] = np.nan
        valid = OUTPUT_ONLY_VALID
    else:
        valid = FULL_STATE_VALID
    us = np.asarray(u, dtype=float) * INPUT_TO_SI
    ur = np.asarray(u_rate, dtype=float) * INPUT_TO_SI
    return Sensors(step, time_ns, mode, valid, *map(float, xs), *map(float, xd),
                   *map(float, us), *map(float, ur))


def ground_truth_message(step: int, time_ns: int, x, x_dot, u) -> GroundTruth:
    """A ``GroundTruth`` message (always the full, noiseless state) from imperial signals."""
    xs = np.asarray(x, dtype=float) * STATE_TO_SI
    xd = np.asarray(x_dot, dtype=float) * STATE_TO_SI
    us = np.asarray(u, dtype=float) * INPUT_TO_SI
    return GroundTruth(step, time_ns, *map(float, xs), *map(float, xd), *map(float, us))


def command_to_imperial(cmd: ActuatorCommand) -> np.ndarray:
    """The commanded input u (imperial) of an ``ActuatorCommand``."""
    return np.array([getattr(cmd, f) for f in ACTUATOR_FIELDS]) / INPUT_TO_SI



def burst_message(step: int, time_ns: int, mode: MeasurementMode, substeps: np.ndarray,
                  sample_period_ns: int) -> SensorBurst:
    """A ``SensorBurst`` from the physics sub-steps (rows [x (7), x_dot (7)], imperial).

    Output-only mode keeps the airspeed and its derivative (as ``Sensors`` does) and sends
    NaN for the other derivatives; unused slots are NaN.
    Built positionally (the field order is ``BURST_SIGNALS`` per slot): this runs every
    sensor period.
    """
    n = min(len(substeps), BURST_MAX_SAMPLES)
    slots = np.full((BURST_MAX_SAMPLES, 1 + len(STATE_DERIVATIVE_FIELDS)), np.nan)
    if n:
        rows = substeps[len(substeps) - n:]
        slots[:n, 0] = rows[:, 0] * FT_TO_M
        if mode is MeasurementMode.OUTPUT_ONLY:
            slots[:n, 1] = rows[:, 7] * STATE_TO_SI[0]
        else:
            slots[:n, 1:] = rows[:, 7:] * STATE_TO_SI
    return SensorBurst(step, time_ns, n, sample_period_ns, *slots.ravel().tolist())
