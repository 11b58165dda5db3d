"""The quaternion attitude of the Quadrotor FMU: flips through pitch and roll of ±90° and beyond
against the independent rotation-matrix model, the gimbal-lock convention of the Euler outputs,
and the ranges and continuity of the attitude outputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmu_helpers import PlantRun, constant_commands, run_plant, state_from_vector
from reference_model import rotation_body_to_world, simulate

from quadcosim.contract import VehicleState
from quadcosim.vehicle import VehicleParams

DEFAULT = VehicleParams()
HOVER_N = DEFAULT.hover_thrust_n / 4.0
ASYMMETRIC = VehicleParams(ixx_kg_m2=0.021, iyy_kg_m2=0.027, izz_kg_m2=0.043)
QUATERNION = ("qw", "qx", "qy", "qz")
EULER = ("phi", "theta", "psi")
FLIP_STEP_S = 0.01
FLIP_STEPS = 200  # 2 s: the vehicle turns over about twenty times
FLIP_REFERENCE_TOLERANCE = 1e-11  # rtol = atol of the reference's DOP853
# Measured at h = 1 ms (docs/fmu.md): |R - R_ref| 1.0e-5 (pitch), 1.6e-5 (roll), position 5e-9 m.
# The Euler-angle model this FMU had before was off by |R - R_ref| = 1.24 in the pitch flip.
ROTATION_TOLERANCE = 1e-4
POSITION_TOLERANCE_M = 1e-6
RATE_TOLERANCE_RAD_S = 1e-6  # of rates up to 146 rad/s; measured 1.1e-8
# The ZYX angles out of the quaternion rebuild its rotation to round-off, except within the
# gimbal-lock band (cos theta < 1e-6) where phi = 0 leaves an error of order cos theta.
EULER_REBUILD_TOLERANCE = 1e-5

FLIPS = [
    # f1 = 0, f3 = 6.8 N: U3 = 1.53 N·m pitches the nose down (+q) through +90°, upside down,
    # -90° and on; U4 != 0 adds yaw, so the Euler kinematics meet their singularity for real.
    pytest.param(DEFAULT, [0.0, HOVER_N, 6.8, HOVER_N], 1, id="pitch-flip"),
    # f4 = 6.8 N, f2 = 0: roll right side up (-p), on distinct inertias (gyroscopic coupling).
    pytest.param(ASYMMETRIC, [HOVER_N, 0.0, HOVER_N, 6.8], 0, id="roll-flip-asymmetric"),
]


def _rotations(run: PlantRun) -> np.ndarray:
    """(N+1, 3, 3) R body -> world of the FMU's quaternion output."""
    from scipy.spatial.transform import Rotation  # here: scipy.spatial costs collection ~0.06 s

    return Rotation.from_quat(run.columns(*QUATERNION), scalar_first=True).as_matrix()


def _euler_rotations(run: PlantRun) -> np.ndarray:
    """(N+1, 3, 3) R = Rz(psi) Ry(theta) Rx(phi) of the FMU's Euler outputs."""
    return np.array([rotation_body_to_world(*angles) for angles in run.columns(*EULER)])


@pytest.fixture(scope="module")
def flip_reference():
    """reference(params, commands) -> the rotation-matrix model's flight of a flip, integrated
    once per flip: it does not depend on the FMI version the test runs on."""
    flights = {}

    def reference(params: VehicleParams, commands: np.ndarray):
        key = (params, commands.tobytes())
        if key not in flights:
            flights[key] = simulate(
                params,
                np.zeros(12),
                commands,
                np.zeros((len(commands), 3)),
                FLIP_STEP_S,
                initial_commands_n=np.full(4, HOVER_N),
                rtol=FLIP_REFERENCE_TOLERANCE,
                atol=FLIP_REFERENCE_TOLERANCE,
            )
        return flights[key]

    return reference


@pytest.mark.parametrize(("params", "commands", "axis"), FLIPS)
def test_a_flip_follows_the_rotation_matrix_reference(
    make_plant, flip_reference, params, commands, axis
) -> None:
    """axis 1: pitch, the body x axis turns through world ±z; axis 0: roll, the body y axis."""
    commands = constant_commands(commands, FLIP_STEPS)
    reference = flip_reference(params, commands)
    plant = make_plant(params, step_s=FLIP_STEP_S)
    plant.reset()
    run = run_plant(plant, commands)

    r_ref = reference.rotations
    # The flight really goes through +90°, upside down and -90° about its axis: the turning body
    # axis (x for pitch, y for roll) points world up and world down, and body z points down.
    turning_axis_up = r_ref[:, 2, 1 - axis]
    assert turning_axis_up.max() > 0.99 and turning_axis_up.min() < -0.99
    assert r_ref[:, 2, 2].min() < -0.99

    assert np.all(np.isfinite(run.values))
    rotation_error = np.linalg.norm(_rotations(run) - r_ref, axis=(1, 2))
    position_error = np.linalg.norm(run.columns("x", "y", "z") - reference.states[:, :3], axis=1)
    assert rotation_error.max() < ROTATION_TOLERANCE, rotation_error.max()
    assert position_error.max() < POSITION_TOLERANCE_M, position_error.max()
    np.testing.assert_allclose(
        run.columns("p", "q", "r"), reference.states[:, 15:18], rtol=0, atol=RATE_TOLERANCE_RAD_S
    )
    # The Euler outputs are the same rotation, in their principal ranges, through the flip.
    np.testing.assert_allclose(
        _euler_rotations(run), _rotations(run), rtol=0, atol=EULER_REBUILD_TOLERANCE
    )
    angles = run.columns(*EULER)
    assert np.all(np.abs(angles[:, [0, 2]]) <= math.pi)
    assert np.all(np.abs(angles[:, 1]) <= math.pi / 2)
    # The quaternion is the integrated state: unit norm and continuous (no sign jumps).
    quaternion = run.columns(*QUATERNION)
    np.testing.assert_allclose(np.linalg.norm(quaternion, axis=1), 1.0, rtol=0, atol=1e-14)
    assert np.all(np.sum(quaternion[1:] * quaternion[:-1], axis=1) > 0.0)


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["theta0=+pi/2", "theta0=-pi/2"])
def test_at_gimbal_lock_phi_is_zero_and_psi_holds_the_combined_angle(make_plant, sign) -> None:
    """theta = +pi/2: R depends on psi - phi alone, theta = -pi/2 on psi + phi (readme.md)."""
    phi0, psi0, rates = 0.3, 0.5, np.array([0.7, -0.4, 0.2])
    plant = make_plant()
    plant.reset(state_from_vector([0, 0, 5, 0, 0, 0, phi0, sign * math.pi / 2, psi0, *rates]))
    outputs = {name: plant.get(name) for name in plant.output_names}
    assert all(math.isfinite(value) for value in outputs.values())
    assert outputs["theta"] == pytest.approx(sign * math.pi / 2, abs=1e-7)
    assert outputs["phi"] == 0.0
    assert outputs["psi"] == pytest.approx(psi0 - sign * phi0, abs=1e-12)
    # The rates of that convention: phi_dot = 0, theta_dot = q, psi_dot = -p sin(theta).
    assert outputs["phi_dot"] == 0.0
    assert outputs["theta_dot"] == pytest.approx(rates[1], abs=1e-12)
    assert outputs["psi_dot"] == pytest.approx(-sign * rates[0], abs=1e-12)
    quaternion = np.array([outputs[name] for name in QUATERNION])
    from scipy.spatial.transform import Rotation

    expected = Rotation.from_euler("ZYX", [psi0, sign * math.pi / 2, phi0])
    np.testing.assert_allclose(
        Rotation.from_quat(quaternion, scalar_first=True).as_matrix(),
        expected.as_matrix(),
        atol=1e-12,
    )
    assert quaternion[0] >= 0.0  # the initial quaternion is taken with w >= 0
    # And the flight goes on from there with finite outputs.
    run = run_plant(plant, constant_commands([HOVER_N] * 4, 50))
    assert np.all(np.isfinite(run.values))


def test_near_gimbal_lock_the_euler_outputs_stay_finite_and_consistent(make_plant) -> None:
    """1e-4 rad from theta = pi/2, outside the lock band: the usual formulas, finite rates."""
    plant = make_plant()
    theta0 = math.pi / 2 - 1e-4
    plant.reset(state_from_vector([0, 0, 0, 0, 0, 0, 0.2, theta0, -0.1, 0.3, 0.2, 0.5]))
    outputs = {name: plant.get(name) for name in plant.output_names}
    assert all(math.isfinite(value) for value in outputs.values())
    assert outputs["phi"] == pytest.approx(0.2, abs=1e-9)
    assert outputs["theta"] == pytest.approx(theta0, abs=1e-12)
    assert outputs["psi"] == pytest.approx(-0.1, abs=1e-9)
    sphi, cphi = math.sin(0.2), math.cos(0.2)
    expected_psi_dot = (0.2 * sphi + 0.5 * cphi) / math.cos(theta0)
    assert outputs["psi_dot"] == pytest.approx(expected_psi_dot, rel=1e-8)


def test_a_yaw_spin_wraps_psi_and_keeps_the_quaternion_continuous(make_plant) -> None:
    """psi is a principal value in (-pi, pi]; the quaternion turns on through w < 0."""
    plant = make_plant(step_s=0.01)
    plant.reset(VehicleState(np.zeros(3), np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 4.0])))
    run = run_plant(plant, constant_commands([HOVER_N] * 4, 250))  # 2.5 s at 4 rad/s: 10 rad
    psi = run["psi"]
    assert np.all(np.abs(psi) <= math.pi)
    np.testing.assert_allclose(np.unwrap(psi), 4.0 * np.arange(251) * 0.01, atol=1e-9)
    np.testing.assert_allclose(run["psi_dot"], 4.0, rtol=1e-12)
    quaternion = run.columns(*QUATERNION)
    np.testing.assert_allclose(quaternion[:, 0], np.cos(2.0 * np.arange(251) * 0.01), atol=1e-9)
    assert quaternion[:, 0].min() < -0.9  # turned more than 180°: w went negative, no sign jump
