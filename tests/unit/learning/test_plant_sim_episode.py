"""Algorithm 1 through plant_sim's NonlinearPlant as the autopilot will drive it.

1 kHz loop: the velocity-form law's command (``autopilot.controller``) is latched each 1 ms
physics step and the actuator ramps to it over the step (``command_ramp_s``), so the actuator
rate is a staircase.
Samples: ``z = [x_p'; e]`` from the plant's ``x_dot`` (an ideal IMU) and ``v`` = the mean of
the measured actuator rates of the steps before and after the sample (the autopilot gets the
later one a step later, so it delays its samples by one step). Absolute-coordinate RK4.
"""

import numpy as np

from autopilot.controller import integrate_rate
from autopilot.learning import (
    default_weights,
    learn_state_feedback,
    lqr_pi,
    relative_cost_gap,
)
from autopilot.learning.presets import SITL_ALGORITHM1

from .vfa import ETA_RAD, system

DESIGN_STATES = [0, 1, 3, 4, 5, 6]


def _episode(seed, settings):
    from plant_sim.simulate import NonlinearPlant
    from plant_sim.trim import trim_at

    s = system()
    Q, R = default_weights()
    K0 = lqr_pi(s, Q, 100 * R)[0]
    trim = trim_at(ETA_RAD)
    h = settings.sample_step_s
    plant = NonlinearPlant(trim.x, trim.u, physics_step_s=h, command_ramp_s=h)
    lower, upper = np.array([-0.2, -1.0]), np.array([0.2, 1.0])
    u_p = np.asarray(trim.u, float)[[2, 3]]
    exc = settings.excitation(2, seed)
    acc = settings.accumulator(7, 2)
    u_cmd = np.array(trim.u, float)
    rate_before = np.zeros(2)  # the plant starts at rest
    n = settings.n_intervals * settings.samples_per_interval
    for k in range(n + 1):
        t = k * h
        xd, x = plant.x_dot, plant.x
        z = np.append(xd[DESIGN_STATES], x[0] - trim.x[0])
        u_p, _ = integrate_rate(u_p, -K0 @ z + exc(t), h, lower, upper)
        u_cmd[[2, 3]] = u_p
        plant.set_command(u_cmd)
        plant.advance(h)
        rate_after = plant.u_rate[[2, 3]]
        acc.add(t, z, 0.5 * (rate_before + rate_after))
        rate_before = rate_after
    return s, Q, R, K0, acc


def test_algorithm1_learns_through_the_nonlinear_plant_service_model():
    gaps = []
    for seed in range(3):
        s, Q, R, K0, acc = _episode(seed, SITL_ALGORITHM1)
        assert acc.full
        r = learn_state_feedback(acc.data(), Q, R, K0)
        assert r.accepted, r.reason
        gaps.append(relative_cost_gap(s, r.K, Q, R))
    print("\nAlgorithm 1 via plant_sim.NonlinearPlant: cost gaps",
          " ".join(f"{g:.2e}" for g in gaps))
    assert max(gaps) <= 1e-3
