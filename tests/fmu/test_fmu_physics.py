"""Dynamics of the Quadrotor FMU against closed-form solutions and an independent scipy model."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from fmu_helpers import constant_commands, run_plant, state_from_vector
from reference_model import rotation_body_to_world, simulate, sinusoidal_inputs, thrust_and_torque

from quadcosim.contract import VehicleState
from quadcosim.vehicle import VehicleParams

DEFAULT = VehicleParams()
HOVER_N = DEFAULT.hover_thrust_n / 4.0
# Distinct inertias, so that a torque divided by the wrong axis' inertia shows.
ASYMMETRIC = VehicleParams(ixx_kg_m2=0.021, iyy_kg_m2=0.027, izz_kg_m2=0.043)
REFERENCE_INITIAL = np.array([0.3, -0.2, 1.0, 0.4, -0.1, 0.2, 0.05, -0.04, 0.3, 0.05, -0.04, 0.1])
EULER = ("phi", "theta", "psi")
POSITION = ("x", "y", "z")
VELOCITY = ("vx", "vy", "vz")
RATES = ("p", "q", "r")
AGREEMENT = 1e-6  # FMU vs scipy reference over 5 s [m], [rad], [m/s], [rad/s], [N], [N·m]


def test_hover_thrust_holds_position_for_20_s(make_plant) -> None:
    plant = make_plant(step_s=0.01)
    start = np.array([1.0, -2.0, 3.0])
    plant.reset(VehicleState.hover_at(start, yaw_rad=0.7))
    run = run_plant(plant, constant_commands([HOVER_N] * 4, 2000))
    assert plant.time_s == pytest.approx(20.0)
    np.testing.assert_allclose(run.columns(*POSITION), np.tile(start, (2001, 1)), rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        run.columns(*EULER), np.tile([0, 0, 0.7], (2001, 1)), rtol=0, atol=1e-12
    )


def test_free_fall_is_the_parabola(make_plant) -> None:
    """RK4 integrates a quadratic exactly: z(t) = z0 + vz0 t - g t^2 / 2 to round-off."""
    plant = make_plant(step_s=0.05)
    initial = np.array([1.0, 2.0, 50.0, 0.5, -0.3, 2.0, 0, 0, 0, 0, 0, 0])
    plant.reset(state_from_vector(initial))
    run = run_plant(plant, constant_commands([0.0] * 4, 40))
    t = np.arange(41) * 0.05
    drop = initial[5] * t - 0.5 * DEFAULT.gravity_m_s2 * t**2
    np.testing.assert_allclose(run["z"][1:] - initial[2], drop[1:], rtol=1e-9)
    np.testing.assert_allclose(run["x"], initial[0] + initial[3] * t, rtol=1e-12)
    np.testing.assert_allclose(run["y"], initial[1] + initial[4] * t, rtol=1e-12)
    np.testing.assert_array_equal(run["U1"], [DEFAULT.hover_thrust_n] + [0.0] * 40)


def test_equal_thrusts_above_hover_climb_at_constant_acceleration(make_plant) -> None:
    plant = make_plant(step_s=0.02)
    thrust_n, z0 = 1.3 * HOVER_N, 2.0
    plant.reset(VehicleState.hover_at(np.array([0.0, 0.0, z0])))
    run = run_plant(plant, constant_commands([thrust_n] * 4, 100))
    t = np.arange(101) * 0.02
    accel = 4.0 * thrust_n / DEFAULT.mass_kg - DEFAULT.gravity_m_s2
    np.testing.assert_allclose(run["z"][1:] - z0, 0.5 * accel * t[1:] ** 2, rtol=1e-9)
    np.testing.assert_allclose(run["az"][1:], accel, rtol=1e-12)
    np.testing.assert_array_equal(run.columns("x", "y", *EULER), 0.0)


@pytest.mark.parametrize(
    ("rotor_deltas", "axis", "sign"),
    [
        pytest.param([0.0, 1.0, 0.0, -1.0], 0, +1.0, id="roll-left-rotor-up"),  # +p: left side up
        pytest.param([-1.0, 0.0, 1.0, 0.0], 1, +1.0, id="pitch-back-rotor-up"),  # +q: nose down
        pytest.param([1.0, -1.0, 1.0, -1.0], 2, +1.0, id="yaw-clockwise-rotors-up"),  # +r: CCW body
        pytest.param([0.0, -1.0, 0.0, 1.0], 0, -1.0, id="roll-right-rotor-up"),
    ],
)
def test_a_single_torque_accelerates_its_own_axis(make_plant, rotor_deltas, axis, sign) -> None:
    delta_n, step_s, steps = 0.2, 0.01, 20
    plant = make_plant(ASYMMETRIC, step_s=step_s)
    plant.reset()
    commands = HOVER_N + delta_n * np.array(rotor_deltas)
    run = run_plant(plant, constant_commands(commands, steps))
    u1, torque = thrust_and_torque(ASYMMETRIC, commands)
    lever = ASYMMETRIC.torque_coeff_m if axis == 2 else ASYMMETRIC.arm_length_m
    assert torque[axis] == pytest.approx(sign * lever * 2.0 * delta_n * (2.0 if axis == 2 else 1.0))
    np.testing.assert_allclose(
        run.columns("U1", "U2", "U3", "U4")[1:],
        np.tile([u1, *torque], (steps, 1)),
        rtol=0,
        atol=1e-15,
    )
    inertia = (ASYMMETRIC.ixx_kg_m2, ASYMMETRIC.iyy_kg_m2, ASYMMETRIC.izz_kg_m2)[axis]
    t = np.arange(steps + 1) * step_s
    rates = run.columns(*RATES)
    np.testing.assert_allclose(rates[:, axis], torque[axis] / inertia * t, rtol=1e-9, atol=1e-15)
    assert np.sign(rates[-1, axis]) == sign
    others = [i for i in range(3) if i != axis]
    np.testing.assert_allclose(rates[:, others], 0.0, atol=1e-12)


def test_gyroscopic_coupling_matches_euler_equations(make_plant) -> None:
    """ω̇(0) from a second-order one-sided difference over two tiny steps = I⁻¹(τ − ω × Iω)."""
    params = VehicleParams(ixx_kg_m2=0.02, iyy_kg_m2=0.03, izz_kg_m2=0.045)
    h_s = 1e-4
    plant = make_plant(params, step_s=h_s, integration_step_s=h_s)
    omega0 = np.array([2.0, -1.5, 3.0])
    plant.reset(VehicleState(np.zeros(3), np.zeros(3), np.array([0.1, -0.2, 0.3]), omega0))
    commands = HOVER_N * np.array([1.05, 0.97, 0.99, 1.02])
    rates = run_plant(plant, constant_commands(commands, 2)).columns(*RATES)
    omega_dot = (-3.0 * rates[0] + 4.0 * rates[1] - rates[2]) / (2.0 * h_s)
    inertia = np.array([params.ixx_kg_m2, params.iyy_kg_m2, params.izz_kg_m2])
    _, torque = thrust_and_torque(params, commands)
    gyroscopic = np.cross(omega0, inertia * omega0)
    assert np.all(np.abs(gyroscopic / inertia) > 0.5 * np.abs(torque / inertia))  # coupling matters
    np.testing.assert_allclose(omega_dot, (torque - gyroscopic) / inertia, rtol=1e-6)


@pytest.fixture(scope="module")
def reference_case():
    """reference_case(params, initial, step_s, steps, **tolerances) -> (commands, force, the scipy
    reference run from `initial` (12,)) for sinusoidal inputs of `steps` steps, integrated once per
    case: it does not depend on the FMI version the test runs on (fmi2 and fmi3 share it)."""
    cases = {}

    def case(params: VehicleParams, initial: np.ndarray, step_s: float, steps: int, **tolerances):
        key = (params, initial.tobytes(), step_s, steps, tuple(sorted(tolerances.items())))
        if key not in cases:
            commands, force = sinusoidal_inputs(params, np.arange(steps) * step_s)
            reference = simulate(
                params,
                initial,
                commands,
                force,
                step_s,
                initial_commands_n=np.full(4, HOVER_N),
                **tolerances,
            )  # XML start: hover
            cases[key] = commands, force, reference
        return cases[key]

    return case


@pytest.mark.parametrize("tau_motor_s", [0.0, 0.05])
def test_fmu_agrees_with_the_independent_scipy_model(
    make_plant, reference_case, tau_motor_s
) -> None:
    params = replace(ASYMMETRIC, motor_time_constant_s=tau_motor_s)
    step_s, steps = 0.01, 500
    commands, force, reference = reference_case(params, REFERENCE_INITIAL, step_s, steps)
    plant = make_plant(params, step_s=step_s)
    plant.reset(state_from_vector(REFERENCE_INITIAL))
    run = run_plant(plant, commands, force)
    assert np.ptp(reference.column("phi")) > 0.1  # the attitude really moves
    for name in (*POSITION, *EULER, *VELOCITY, *RATES, "U1", "U2", "U3", "U4"):
        np.testing.assert_allclose(
            run[name], reference.column(name), rtol=0, atol=AGREEMENT, err_msg=name
        )


@pytest.mark.parametrize("tau_motor_s", [0.0, 0.02])
def test_halving_the_internal_step_cuts_the_error_16_fold(
    make_plant, reference_case, tau_motor_s
) -> None:
    """Classic RK4 is fourth order: error(h) / error(h/2) ~ 2^4."""
    params = replace(ASYMMETRIC, motor_time_constant_s=tau_motor_s)
    step_s, steps = 0.008, 125
    fast_initial = REFERENCE_INITIAL.copy()
    fast_initial[9:12] = [1.0, -2.0, 0.5]  # brisk body rates make the truncation error visible
    commands, force, reference = reference_case(
        params, fast_initial, step_s, steps, rtol=1e-12, atol=1e-14
    )
    names = (*POSITION, *EULER, *RATES)
    errors = []
    for h_s in (0.004, 0.002, 0.001):
        plant = make_plant(params, step_s=step_s, integration_step_s=h_s)
        plant.reset(state_from_vector(fast_initial))
        run = run_plant(plant, commands, force)
        errors.append(max(np.max(np.abs(run[n] - reference.column(n))) for n in names))
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(10.0 <= r <= 22.0 for r in ratios), (errors, ratios)


def test_acceleration_outputs_are_the_velocity_derivative(make_plant) -> None:
    """Tilted, not rotating, equal thrusts: a is constant and exactly Δv/Δt.

    Row 0 (right after reset) reports a for the start-value inputs, so the checks begin at row 1.
    """
    step_s, steps = 0.01, 50
    plant = make_plant(step_s=step_s)
    plant.reset(
        VehicleState(
            np.zeros(3), np.array([1.0, 0.0, -0.5]), np.array([0.1, -0.2, 0.5]), np.zeros(3)
        )
    )
    run = run_plant(
        plant, constant_commands([1.1 * HOVER_N] * 4, steps), np.tile([0.4, -0.3, 0.2], (steps, 1))
    )
    accel = run.columns("ax", "ay", "az")
    finite_difference = np.diff(run.columns(*VELOCITY), axis=0) / step_s
    assert np.linalg.norm(accel[1, :2]) > 0.1  # the tilt shows in the horizontal acceleration
    np.testing.assert_allclose(finite_difference, accel[1:], rtol=0, atol=1e-9)
    np.testing.assert_allclose(accel[1:], np.tile(accel[1], (steps, 1)), rtol=0, atol=1e-12)


def test_acceleration_and_euler_rate_outputs_match_central_differences(make_plant) -> None:
    step_s, steps = 0.001, 300
    plant = make_plant(ASYMMETRIC, step_s=step_s)
    plant.reset(state_from_vector(REFERENCE_INITIAL))
    commands = constant_commands(HOVER_N * np.array([1.04, 0.98, 0.97, 1.03]), steps)
    run = run_plant(plant, commands, np.tile([0.2, 0.1, -0.3], (steps, 1)))
    pairs = ((VELOCITY, ("ax", "ay", "az")), (EULER, ("phi_dot", "theta_dot", "psi_dot")))
    for integrated, rates in pairs:
        central = (run.columns(*integrated)[2:] - run.columns(*integrated)[:-2]) / (2.0 * step_s)
        np.testing.assert_allclose(
            central, run.columns(*rates)[1:-1], rtol=0, atol=1e-5, err_msg=str(rates)
        )


def test_quaternion_output_is_the_zyx_euler_rotation(make_plant) -> None:
    step_s, steps = 0.01, 200
    plant = make_plant(ASYMMETRIC, step_s=step_s)
    initial = REFERENCE_INITIAL.copy()
    initial[9:12] = [1.5, -1.0, 2.0]
    plant.reset(state_from_vector(initial))
    commands, force = sinusoidal_inputs(ASYMMETRIC, np.arange(steps) * step_s)
    run = run_plant(plant, commands, force)
    quaternion = run.columns("qw", "qx", "qy", "qz")
    euler = run.columns(*EULER)
    from scipy.spatial.transform import Rotation  # here: scipy.spatial costs collection ~0.06 s

    expected = Rotation.from_euler("ZYX", euler[:, ::-1]).as_quat(scalar_first=True)
    same_sign = np.sign(np.sum(quaternion * expected, axis=1))[:, None]
    np.testing.assert_allclose(quaternion, same_sign * expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(quaternion, axis=1), 1.0, rtol=0, atol=1e-14)
    assert np.ptp(euler, axis=0).min() > 0.2  # all three angles move
    for k in (0, steps // 2, steps):  # body -> world: the quaternion turns body z into the thrust
        rotation = Rotation.from_quat(quaternion[k], scalar_first=True).as_matrix()
        np.testing.assert_allclose(rotation, rotation_body_to_world(*euler[k]), atol=1e-12)
