"""The z sources behind one call: which one runs, and what each gives the law and the data."""

import dataclasses

import numpy as np

from autopilot.baseline import load_design_model, with_model
from autopilot.boundary import Measurement
from autopilot.settings import ControlSettings
from autopilot.z_sources import LastStep, ZSources

H = 0.01
X = np.array([68.0, 0.05, 40000.0, 0.05, 0.0, 0.0873, 0.0])
XD = np.array([0.3, 0.01, 1.2, -0.02, 0.004, 0.05, -0.1])


def _m(step=1, x_dot=XD, missing=0):
    return Measurement(step, int(step * H * 1e9), True, X.copy(), np.asarray(x_dot, float),
                       np.array([0.0, 0.0, 0.01, -0.02, 0.0]), np.zeros(5), missing)


def test_measured_z_is_the_derivatives_and_the_error_panelled_from_the_last_step():
    zs = ZSources(ControlSettings())
    last = LastStep(0, np.arange(8.0), True, np.zeros(2))
    out = zs.step(_m(), None, 67.5, H, last, exciting=False)
    np.testing.assert_array_equal(out.z, np.append(XD, 0.5))
    np.testing.assert_array_equal(out.Z[0], np.arange(8.0))  # the panel starts where it ended
    assert out.h_sub == H and not zs.uses_filters and not zs.state_filters_running


def test_missing_derivatives_switch_to_the_state_variable_filters():
    zs = ZSources(ControlSettings())
    xd = XD.copy()
    xd[0] = np.nan
    out = zs.step(_m(x_dot=xd, missing=1), None, 68.0, H, None, exciting=False)
    assert zs.uses_filters and zs.state_filters_running
    assert out.Z.shape == (2, 8) and np.all(np.isfinite(out.z))


def test_algorithm_2_gives_the_filter_states_and_the_measured_error_to_the_law():
    zs = ZSources(ControlSettings(algorithm=2))
    zs.engage(_m(step=0))
    out = zs.step(_m(), None, 67.0, H, None, exciting=False)
    assert out.Z.shape[1] == 19 and zs.uses_filters
    assert out.z[-1] == 1.0  # the law's e is V - V_ref as measured


def test_the_hold_filter_is_wanted_only_with_a_model_and_takes_over_once_converged():
    s = ControlSettings(hold_estimator=True)
    assert not ZSources(s).hold_filter_wanted()  # no design model
    zs = ZSources(with_model(s, load_design_model()))
    assert zs.hold_filter_wanted() and zs.hold_filter_starting()
    zs_off = ZSources(dataclasses.replace(zs.s, hold_estimator=False))
    assert not zs_off.hold_filter_wanted() and not zs_off.hold_filter_starting()
