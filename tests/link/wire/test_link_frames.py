"""Frame conversions ENU/FLU <-> NED/FRD: round trips, MAVROS's constants, known poses."""

import math

import numpy as np
import pytest

from quadcosim.contract import VehicleState
from quadcosim.link.wire import frames

N_RANDOM = 200


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _random_euler(rng):
    return np.array(
        [rng.uniform(-math.pi, math.pi), rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi)]
    )


def _random_state(rng):
    return VehicleState(
        rng.normal(size=3) * 3.0, rng.normal(size=3), _random_euler(rng), rng.normal(size=3)
    )


def _same_rotation(q1, q2):
    return min(np.linalg.norm(q1 - q2), np.linalg.norm(q1 + q2)) < 1e-12


def _angle_diff(a, b):
    return np.abs(np.remainder(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi)


def test_vector_maps_swap_axes_and_are_involutions():
    v = np.array([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(frames.enu_to_ned(v), [2.0, 1.0, -3.0])
    np.testing.assert_array_equal(frames.flu_to_frd(v), [1.0, -2.0, -3.0])
    np.testing.assert_array_equal(frames.ned_to_enu(frames.enu_to_ned(v)), v)
    np.testing.assert_array_equal(frames.frd_to_flu(frames.flu_to_frd(v)), v)


def test_euler_to_quaternion_is_rz_ry_rx():
    rng = np.random.default_rng(1)
    for _ in range(N_RANDOM):
        phi, theta, psi = e = _random_euler(rng)
        expected = _rz(psi) @ _ry(theta) @ _rx(phi)
        np.testing.assert_allclose(
            frames.quaternion_to_rotation(frames.euler_to_quaternion(e)), expected, atol=1e-12
        )


def test_euler_quaternion_round_trip():
    rng = np.random.default_rng(2)
    for _ in range(N_RANDOM):
        e = _random_euler(rng)
        back = frames.quaternion_to_euler(frames.euler_to_quaternion(e))
        assert np.all(_angle_diff(back, e) < 1e-9)


def test_constants_are_mavros_quaternion_from_rpy():
    # MAVROS: NED_ENU_Q = quaternion_from_rpy(pi, 0, pi/2); AIRCRAFT_BASELINK_Q = (pi, 0, 0)
    assert _same_rotation(frames.Q_NED_ENU, frames.euler_to_quaternion([math.pi, 0, math.pi / 2]))
    assert _same_rotation(frames.Q_FLU_FRD, frames.euler_to_quaternion([math.pi, 0, 0]))


def test_constant_rotations_match_the_vector_maps():
    rng = np.random.default_rng(3)
    for v in rng.normal(size=(20, 3)):
        np.testing.assert_allclose(
            frames.quaternion_to_rotation(frames.Q_NED_ENU) @ v, frames.enu_to_ned(v), atol=1e-12
        )
        np.testing.assert_allclose(
            frames.quaternion_to_rotation(frames.Q_FLU_FRD) @ v, frames.flu_to_frd(v), atol=1e-12
        )


def test_orientation_maps_body_vectors_consistently():
    # a body vector seen in the world must be the same arrow in both conventions
    rng = np.random.default_rng(4)
    for _ in range(N_RANDOM):
        q_enu = frames.euler_to_quaternion(_random_euler(rng))
        q_ned = frames.orientation_enu_flu_to_ned_frd(q_enu)
        b_flu = rng.normal(size=3)
        world_enu = frames.body_to_world(q_enu, b_flu)
        world_ned = frames.body_to_world(q_ned, frames.flu_to_frd(b_flu))
        np.testing.assert_allclose(world_ned, frames.enu_to_ned(world_enu), atol=1e-12)


def test_orientation_map_is_its_own_inverse():
    rng = np.random.default_rng(5)
    for _ in range(N_RANDOM):
        q = frames.euler_to_quaternion(_random_euler(rng))
        twice = frames.orientation_ned_frd_to_enu_flu(frames.orientation_enu_flu_to_ned_frd(q))
        np.testing.assert_allclose(twice, q, atol=1e-12)


def test_ned_euler_relation():
    rng = np.random.default_rng(6)
    for _ in range(N_RANDOM):
        phi, theta, psi = e = _random_euler(rng)
        q_ned = frames.orientation_enu_flu_to_ned_frd(frames.euler_to_quaternion(e))
        ned = frames.quaternion_to_euler(q_ned)
        assert np.all(_angle_diff(ned, [phi, -theta, math.pi / 2 - psi]) < 1e-9)


def test_level_facing_east_is_ned_yaw_plus_90_degrees():
    ned = frames.state_to_ned(VehicleState.hover_at(np.array([1.0, 2.0, 3.0]), yaw_rad=0.0))
    h = math.sqrt(0.5)
    np.testing.assert_allclose(ned.quaternion, [h, 0.0, 0.0, h], atol=1e-15)
    np.testing.assert_allclose(
        frames.quaternion_to_euler(ned.quaternion), [0, 0, math.pi / 2], atol=1e-15
    )
    np.testing.assert_array_equal(ned.position_m, [2.0, 1.0, -3.0])


def test_enu_yaw_90_faces_north_which_is_ned_yaw_zero():
    ned = frames.state_to_ned(VehicleState.hover_at(np.zeros(3), yaw_rad=math.pi / 2))
    np.testing.assert_allclose(ned.quaternion, [1.0, 0.0, 0.0, 0.0], atol=1e-15)
    nose = frames.body_to_world(ned.quaternion, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(nose, [1.0, 0.0, 0.0], atol=1e-15)  # North


def test_pitched_pose_nose_down_in_both_frames():
    theta = 0.3  # positive pitch about body y-left: nose down in FLU
    state = VehicleState(np.zeros(3), np.zeros(3), np.array([0.0, theta, math.pi / 2]), np.zeros(3))
    ned = frames.state_to_ned(state)
    np.testing.assert_allclose(
        frames.quaternion_to_euler(ned.quaternion), [0.0, -theta, 0.0], atol=1e-12
    )
    nose = frames.body_to_world(ned.quaternion, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(nose, [math.cos(theta), 0.0, math.sin(theta)], atol=1e-12)


def test_rolled_pose_right_wing_down_in_both_frames():
    phi = 0.2  # positive roll about forward in FLU lifts the left side
    ned = frames.state_to_ned(
        VehicleState(np.zeros(3), np.zeros(3), np.array([phi, 0, 0.0]), np.zeros(3))
    )
    np.testing.assert_allclose(frames.quaternion_to_euler(ned.quaternion)[0], phi, atol=1e-12)
    right_wing = frames.body_to_world(ned.quaternion, [0.0, 1.0, 0.0])  # FRD +y
    assert right_wing[2] > 0.0  # points down


def test_body_rates_and_velocity_conversion():
    state = VehicleState(
        np.zeros(3), np.array([1.0, 2.0, 3.0]), np.zeros(3), np.array([0.1, 0.2, 0.3])
    )
    ned = frames.state_to_ned(state)
    np.testing.assert_array_equal(ned.velocity_m_s, [2.0, 1.0, -3.0])
    np.testing.assert_array_equal(ned.body_rates_rad_s, [0.1, -0.2, -0.3])


def test_state_round_trip_random():
    rng = np.random.default_rng(7)
    for _ in range(N_RANDOM):
        state = _random_state(rng)
        ned = frames.state_to_ned(state)
        assert ned.quaternion[0] >= 0.0
        back = frames.ned_to_state(ned)
        np.testing.assert_allclose(back.position_m, state.position_m, atol=1e-12)
        np.testing.assert_allclose(back.velocity_m_s, state.velocity_m_s, atol=1e-12)
        np.testing.assert_allclose(back.body_rates_rad_s, state.body_rates_rad_s, atol=1e-12)
        assert np.all(_angle_diff(back.euler_rad, state.euler_rad) < 1e-9)


def test_yaw_beyond_pi_comes_back_wrapped():
    state = VehicleState.hover_at(np.zeros(3), yaw_rad=4.0)
    back = frames.ned_to_state(frames.state_to_ned(state))
    assert back.euler_rad[2] == pytest.approx(4.0 - 2 * math.pi, abs=1e-12)


def test_yaw_setpoint_map_is_exact_involution():
    for yaw in (-7.0, -1.0, 0.0, 0.5, 3.0, 10.0):
        assert frames.yaw_ned_to_enu(frames.yaw_enu_to_ned(yaw)) == pytest.approx(yaw, abs=1e-15)


def test_wrap_angle_range():
    for a in np.linspace(-20, 20, 401):
        w = frames.wrap_angle(a)
        assert -math.pi < w <= math.pi
        assert _angle_diff(w, a) < 1e-12
    assert frames.wrap_angle(-math.pi) == math.pi


def test_gimbal_lock_gives_finite_angles():
    q = frames.euler_to_quaternion([0.3, math.pi / 2, 0.1])
    e = frames.quaternion_to_euler(q)
    assert np.all(np.isfinite(e))
    assert e[1] == pytest.approx(math.pi / 2, abs=1e-6)


@pytest.mark.parametrize("bad", [[0, 0, 0, 0], [math.nan, 1, 0, 0], [math.inf, 0, 0, 0]])
def test_bad_quaternion_raises(bad):
    with pytest.raises(ValueError, match="quaternion"):
        frames.quaternion_to_euler(np.array(bad, dtype=float))
