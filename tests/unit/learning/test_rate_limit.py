"""When the actuator rate limit bites, the learner must use the measured rate, not v."""

import numpy as np

from autopilot.learning.accumulator import accumulate
from autopilot.learning.algorithm1 import learn_state_feedback
from autopilot.learning.augmented import lqr_pi
from autopilot.learning.excitation import sum_of_sines
from autopilot.learning.presets import ALGORITHM1, default_weights

from .vfa import system


def _rate_limited_episode(limit_rad_s, seed=0):
    """RK4 (4 sub-steps per 1 ms sample) on z' = A z + B sat(v), v = -K0 z + e."""
    s = system()
    Q, R = default_weights()
    K0 = lqr_pi(s, Q, 100 * R)[0]
    ex = sum_of_sines(2, rms=1.0, seed=seed)
    h, sub = ALGORITHM1.sample_step_s, 4
    n = ALGORITHM1.n_intervals * ALGORITHM1.samples_per_interval
    hs = h / sub

    def rates(t, z):
        v_cmd = -K0 @ z + ex(t)
        return v_cmd, np.clip(v_cmd, -limit_rad_s, limit_rad_s)

    def f(t, z):
        return s.A @ z + s.B @ rates(t, z)[1]

    z = np.zeros(7)
    Z, V_cmd, V_act = np.empty((n + 1, 7)), np.empty((n + 1, 2)), np.empty((n + 1, 2))
    for k in range(n + 1):
        t = k * h
        Z[k] = z
        V_cmd[k], V_act[k] = rates(t, z)
        for j in range(sub):
            tj = t + j * hs
            k1 = f(tj, z)
            k2 = f(tj + hs / 2, z + hs / 2 * k1)
            k3 = f(tj + hs / 2, z + hs / 2 * k2)
            k4 = f(tj + hs, z + hs * k3)
            z = z + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s, Q, R, K0, Z, V_cmd, V_act


def test_measured_rate_keeps_the_gain_right_when_the_rate_limit_bites():
    s, Q, R, K0, Z, V_cmd, V_act = _rate_limited_episode(limit_rad_s=1.5)
    clipped = np.mean(np.any(V_cmd != V_act, axis=1))
    assert 0.05 < clipped < 0.5  # the limit is active a sizeable part of the time
    K_lqr, _ = lqr_pi(s, Q, R)
    errs = {}
    for name, V in (("commanded", V_cmd), ("measured", V_act)):
        data = accumulate(Z, V, ALGORITHM1.samples_per_interval, ALGORITHM1.sample_step_s)
        r = learn_state_feedback(data, Q, R, K0)
        errs[name] = (np.linalg.norm(r.K - K_lqr) / np.linalg.norm(K_lqr) if r.accepted
                      else np.inf)
    # The clipped rate has kinks inside intervals, which costs the quadrature its order:
    # about 1e-3 instead of 1e-9. The commanded rate violates the data identity outright (the
    # checks reject it here; either way it must be far worse).
    assert errs["measured"] < 1e-2
    assert errs["commanded"] > 100 * errs["measured"]
