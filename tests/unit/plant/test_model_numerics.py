"""Numerical properties of the model, linearization and integrators (issue 2)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from hfa_bus import PlantModel
from hfa_bus.units import LBF_TO_N
from plant_sim.atmosphere import atmosphere, density_fast, density_slug_ft3, layer_bases
from plant_sim.linearize import design_model, jacobian, linearize
from plant_sim.model import state_derivative
from plant_sim.params import DEFAULT_PARAMS, ActuatorLimits, Variant
from plant_sim.simulate import LinearPlant, NonlinearPlant
from plant_sim.trim import TrimError, trim_at, trim_free_alpha

INF_RATE = ActuatorLimits(rate=(math.inf,) * 5)


def test_density_at_40000_ft_is_the_reference_value():
    # The 1976 US Standard Atmosphere (NOAA/NASA/USAF, its tables in SI), independently of
    # the module: at sea level rho = 1.2250 kg/m^3; at 40,000 ft geometric (12,192 m,
    # geopotential 12,168.7 m, in the isothermal layer at 216.65 K above 11 km, where
    # p = 22,632.06 Pa exp(-0.034163 K/m (H - 11,000 m) / 216.65 K) = 18,823 Pa)
    # rho = 0.30267 kg/m^3. One slug is 14.59390294 kg, one foot 0.3048 m (exact).
    kg_m3_per_slug_ft3 = 14.59390294 / 0.3048**3  # 515.3788
    assert density_slug_ft3(40_000.0) == pytest.approx(0.30267 / kg_m3_per_slug_ft3, rel=1e-4)
    assert density_slug_ft3(0.0) == pytest.approx(1.2250 / kg_m3_per_slug_ft3, rel=1e-4)
    assert density_fast(40_000.0) == pytest.approx(density_slug_ft3(40_000.0), rel=1e-14)
    # Sea level and the derived tropopause base of the reference table (atmosphere4.m).
    h_b, _, t_b, p_b, r_b = layer_bases()[1]
    assert h_b == 36_089.239
    assert t_b == pytest.approx(389.97, rel=1e-8)
    assert p_b == pytest.approx(472.675801650081, rel=1e-12)
    assert r_b == pytest.approx(0.000706115448911997, rel=1e-12)


@pytest.mark.parametrize("h", [-100_000.0, 1e9, math.nan])
def test_atmosphere_rejects_altitudes_outside_the_table(h):
    with pytest.raises(ValueError):
        atmosphere(h)
    assert math.isnan(density_fast(h))


def test_linearizing_a_linear_system_returns_its_matrices():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(7, 7))
    b = rng.normal(size=(7, 5))
    a_hat, b_hat = linearize(lambda x, u: a @ x + b @ u, rng.normal(size=7), rng.normal(size=5))
    np.testing.assert_allclose(a_hat, a, atol=1e-8)
    np.testing.assert_allclose(b_hat, b, atol=1e-8)


def test_jacobian_agrees_with_an_independent_difference_scheme():
    tp = trim_at(math.radians(5.0))
    a_c, b_c = linearize(state_derivative, tp.x, tp.u, scheme="central")
    a_r, b_r = linearize(state_derivative, tp.x, tp.u, scheme="richardson")
    assert np.linalg.norm(a_c - a_r) <= 1e-7 * np.linalg.norm(a_c)
    assert np.linalg.norm(b_c - b_r) <= 1e-7 * np.linalg.norm(b_c)
    with pytest.raises(ValueError):
        jacobian(lambda z: z, np.ones(2), scheme="forward-ish")


def test_trim_held_for_60_s_changes_airspeed_by_less_than_1e6():
    tp = trim_at(math.radians(5.0))
    plant = NonlinearPlant(tp.x, tp.u)
    for _ in range(600):
        plant.set_command(tp.u)
        plant.advance(0.1)
    assert plant.t_s == pytest.approx(60.0)
    assert abs(plant.x[0] - tp.x[0]) < 1e-6
    assert np.max(np.abs(plant.x[[1, 3, 4, 5, 6]] - tp.x[[1, 3, 4, 5, 6]])) < 1e-8


def _perturbed_runs(eps):
    """Nonlinear vs linear plant under the same small input pulse train of size eps."""
    tp = trim_at(math.radians(5.0))
    params = replace(DEFAULT_PARAMS, actuators=INF_RATE)
    dm = design_model(tp.eta_rad, params, trim=tp)
    nl = NonlinearPlant(tp.x, tp.u, params)
    lin = LinearPlant.from_design(dm, params)
    rng = np.random.default_rng(3)
    pulses = rng.normal(size=(40, 5)) * np.array([10.0, 0.0, 1.0, 1.0, 1.0])
    worst = 0.0
    for p in pulses:
        cmd = tp.u + eps * p
        nl.set_command(cmd)
        lin.set_command(cmd)
        nl.advance(0.05)
        lin.advance(0.05)
        worst = max(worst, float(np.max(np.abs(nl.x - lin.x)[[0, 1, 3, 4, 5, 6]])))
    return worst


def test_small_perturbations_of_nonlinear_and_linear_plants_agree_to_second_order():
    e1 = _perturbed_runs(1e-4)
    e2 = _perturbed_runs(2e-4)
    # Difference is the quadratic remainder: doubling eps multiplies it by about 4.
    assert e1 < 1e-5
    assert 3.5 < e2 / e1 < 4.5


def test_linear_plant_matches_matrix_exponential_solution():
    tp = trim_at(math.radians(5.0))
    dm = design_model(tp.eta_rad, trim=tp)
    params = replace(DEFAULT_PARAMS, actuators=INF_RATE)
    lin = LinearPlant.from_design(dm, params)
    du = np.array([1.0, 0.0, 1e-3, -1e-3, 0.0])
    lin.set_command(tp.u + du)
    lin.advance(2.0)
    from scipy.linalg import expm

    n = 7
    big = np.zeros((n + 5, n + 5))
    big[:n, :n] = dm.A_full
    big[:n, n:] = dm.B_full
    dx = (expm(big * 2.0) @ np.concatenate([np.zeros(n), du]))[:n]
    np.testing.assert_allclose(lin.x - tp.x, dx, rtol=1e-9, atol=1e-12)


def test_rate_limited_actuator_slews_and_position_limits_clamp():
    tp = trim_at(math.radians(5.0))
    plant = NonlinearPlant(tp.x, tp.u)
    cmd = tp.u.copy()
    cmd[2] = 5.0  # beyond the +-0.2 rad aileron limit
    assert plant.set_command(cmd)
    assert plant.actuators.saturated[2]
    np.testing.assert_array_equal(plant.actuators.command[2], 0.2)
    plant.advance(0.05)  # 2 rad/s default rate limit -> 0.1 rad in 0.05 s
    assert plant.u[2] == pytest.approx(tp.u[2] + 0.1, abs=1e-12)
    assert plant.u_rate[2] == pytest.approx(2.0)
    plant.advance(0.05)
    assert plant.u[2] == pytest.approx(0.2)


def test_non_finite_commands_are_refused_and_the_last_command_holds():
    tp = trim_at(math.radians(5.0))
    plant = NonlinearPlant(tp.x, tp.u)
    bad = tp.u.copy()
    bad[2] = math.nan
    assert not plant.set_command(bad)
    assert not plant.set_command([1.0, 2.0])
    assert not plant.set_command("not a command")
    assert plant.actuators.rejected == 3
    np.testing.assert_array_equal(plant.actuators.command, tp.u)
    plant.advance(1.0)
    assert abs(plant.x[0] - tp.x[0]) < 1e-9


def test_physics_step_must_divide_the_advance_duration():
    tp = trim_at(math.radians(5.0))
    plant = NonlinearPlant(tp.x, tp.u)
    with pytest.raises(ValueError):
        plant.advance(0.0031)
    with pytest.raises(ValueError):
        NonlinearPlant(tp.x, tp.u, physics_step_s=0.0)


def test_geometric_variant_trims_and_differs_from_sim_vfa():
    geo = DEFAULT_PARAMS.with_variant("geometric")
    assert geo.variant is Variant.GEOMETRIC
    t_geo = trim_at(math.radians(10.0), geo)
    t_ref = trim_at(math.radians(10.0))
    assert t_geo.residual < 1e-12
    assert not np.allclose(t_geo.u, t_ref.u, rtol=1e-3)
    with pytest.raises(ValueError, match="unknown model variant"):
        DEFAULT_PARAMS.with_variant("sim-vfb")


def test_alpha_free_trim_recovers_the_papers_trim_when_given_its_aileron():
    ref = trim_at(math.radians(5.0))
    free = trim_free_alpha(math.radians(5.0), delta_ao_rad=float(ref.u[2]))
    assert free.x[1] == pytest.approx(ref.x[1], rel=1e-8)
    np.testing.assert_allclose(free.u, ref.u, rtol=1e-7, atol=1e-12)


def test_trim_that_cannot_converge_reports_its_residual():
    with pytest.raises(TrimError) as info:
        trim_at(math.radians(5.0), max_iterations=1)
    assert info.value.residual > 1e-9
    assert "did not converge" in str(info.value) and "residual" in str(info.value)


def test_trim_outside_actuator_limits_is_flagged():
    slow = trim_at(math.radians(5.0), v_ft_s=3.0)  # solvable on paper, not flyable
    assert slow.residual < 1e-9
    assert not slow.within_limits


@pytest.mark.parametrize("eta_deg", [-1.0, 40.5, math.nan, math.inf])
def test_trim_rejects_dihedral_outside_the_range(eta_deg):
    with pytest.raises(ValueError):
        trim_at(math.radians(eta_deg))


def test_parameters_reject_non_finite_and_bad_limits():
    with pytest.raises(ValueError):
        replace(DEFAULT_PARAMS, span_ft=math.nan)
    with pytest.raises(ValueError):
        ActuatorLimits(lower=(0, 0, 0, 0, 0), upper=(1, 1, 1, 1, -1))
    with pytest.raises(ValueError):
        ActuatorLimits(rate=(1.0, 1.0, 0.0, 1.0, 1.0))


def test_ramped_commands_make_the_sampled_data_exact_for_the_design_model():
    """With ramped commands z = [x_p'; e] obeys z' = A z + B v exactly between samples."""
    from scipy.linalg import expm

    tp = trim_at(math.radians(5.0))
    dm = design_model(tp.eta_rad, trim=tp)
    a_full = dm.A_full.copy()
    a_full[:, 2] = 0.0  # the design model drops the altitude
    lin = LinearPlant(a_full, dm.B_full, tp.x, tp.u, command_ramp_s=0.01)
    a = np.zeros((7, 7))
    a[:6, :6] = dm.A
    a[6, :6] = dm.C
    b = np.vstack([dm.B, np.zeros((1, 2))])
    big = np.zeros((9, 9))
    big[:7, :7] = a
    big[:7, 7:] = b
    e = expm(big * 0.01)
    rng = np.random.default_rng(0)
    u = tp.u.copy()
    idx = [0, 1, 3, 4, 5, 6]
    zs, vs = [], []
    for _ in range(100):
        zs.append(np.concatenate([lin.x_dot[idx], [lin.x[0] - tp.x[0]]]))
        v = rng.normal(size=2) * 1e-3
        vs.append(v)
        u[[2, 3]] += v * 0.01
        lin.set_command(u)
        lin.advance(0.01)
    z, v = np.array(zs), np.array(vs)
    pred = z[:-1] @ e[:7, :7].T + v[:-1] @ e[:7, 7:].T
    scale = np.abs(np.diff(z, axis=0)).max(axis=0)
    assert np.max(np.abs(z[1:] - pred) / scale) < 1e-9
    np.testing.assert_allclose(lin.u_rate[[2, 3]], v[-1], rtol=1e-9)


def test_a_plant_that_leaves_the_flight_envelope_resets_to_trim_and_says_why():
    from hfa_bus import ActuatorCommand
    from plant_sim.core import PlantConfig, PlantCore

    core = PlantCore(PlantConfig())
    u = core.trim.u.copy()
    u[3] = 1.0  # full elevator: the aircraft loops and stalls
    cmd = ActuatorCommand(0, 0, u[0] * 4.4482216152605, *map(float, u[1:]))
    core.apply_command(cmd)
    for _ in range(2000):
        core.advance()
        if core.resets_on_divergence:
            break
    assert core.resets_on_divergence == 1
    assert "departed" in core.last_departure and "outside" in core.last_departure
    np.testing.assert_allclose(core.sim.x, core.trim.x)  # back at trim, still counting steps
    assert core.step > 1


def test_tiny_perturbations_keep_their_digits_because_rk4_integrates_deviations():
    # The response to a 1e-11 rad command step must be 1/100 of the response to 1e-9
    # (the nonlinearity is far below either). Integrating the absolute state, every RK4
    # increment added to V = 68 ft/s keeps few digits and the rounding random-walks: the
    # ratio was off by 2.9e-3 in V (measured); on deviations it holds to about 1e-5.
    tp = trim_at(math.radians(5.0))
    responses = []
    for amplitude in (1e-11, 1e-9):
        plant = NonlinearPlant(tp.x, tp.u)
        u = np.array(tp.u, float)
        u[3] += amplitude
        plant.set_command(u)
        for _ in range(1000):
            plant.advance(0.01)
        responses.append((plant.x - tp.x) / amplitude)
    design = [0, 1, 3, 4, 5, 6]  # h (index 2) barely moves in 10 s
    mismatch = np.abs(responses[0] - responses[1])[design] / np.abs(responses[1])[design]
    assert np.all(mismatch < 1e-4), mismatch


def _hold_commands(plant, seconds, u):
    for _ in range(int(round(seconds / plant.config.sensor_period_s))):
        plant.apply_command_imperial(plant.step, u)
        plant.advance()


def test_a_trim_move_shifts_the_airframe_inputs_and_sensors_keep_the_command_frame():
    from plant_sim.core import OFFSET_INPUTS, PlantConfig, PlantCore

    plant = PlantCore(PlantConfig(eta0_rad=math.radians(5.0)))
    u_cmd = plant.trim.u.copy()
    target = trim_at(math.radians(8.0))
    took = plant.move_trim(math.radians(8.0))
    assert took == pytest.approx(15.0)  # 3 deg at the default 0.2 deg/s
    _hold_commands(plant, 7.5, u_cmd)
    assert math.degrees(plant.eta_now_rad) == pytest.approx(6.5, abs=0.01)
    assert plant.moving_trim
    _hold_commands(plant, 8.0, u_cmd)
    assert not plant.moving_trim and plant.status().eta0_rad == pytest.approx(math.radians(8))
    idx = list(OFFSET_INPUTS)
    shift = target.u[idx] - trim_at(math.radians(5.0)).u[idx]
    np.testing.assert_allclose(plant.sim.u[idx] - u_cmd[idx], shift, atol=1e-12)  # physical
    sensed = plant.sensors()
    assert sensed.thrust_n == pytest.approx(u_cmd[0] * LBF_TO_N, rel=1e-12)
    truth = plant.ground_truth()
    assert truth.thrust_n == pytest.approx(target.u[0] * LBF_TO_N, rel=1e-9)


def test_a_trim_move_is_refused_on_the_linear_plant_and_outside_the_trims():
    from plant_sim.core import PlantConfig, PlantCore

    linear = PlantCore(PlantConfig(model=PlantModel.LINEAR))
    with pytest.raises(ValueError, match="linear plant"):
        linear.move_trim(math.radians(8.0))
    plant = PlantCore(PlantConfig())
    for bad in (math.nan, math.radians(45.0), -0.5):
        with pytest.raises(ValueError):
            plant.move_trim(bad)
    assert plant.eta0_rad == pytest.approx(math.radians(5.0)) and not plant.moving_trim
