"""Frame conversions between the plant (world ENU, body FLU) and MAVLink (local NED, body FRD).

Plant frames (docs/mavlink.md §3): world x = East, y = North, z = Up; body x forward, y left, z up
(FLU);
attitude as ZYX Euler angles (phi, theta, psi), body-to-world rotation
R = Rz(psi) Ry(theta) Rx(phi).

MAVLink frames: MAV_FRAME_LOCAL_NED (x = North, y = East, z = Down) and MAV_FRAME_BODY_FRD
(x forward, y right, z down). The conversion is the one MAVROS applies (ftf_frame_conversions):

- vectors, world:  ENU -> NED is (x, y, z) -> (y, x, -z); the same map goes back;
- vectors, body:   FLU -> FRD is (x, y, z) -> (x, -y, -z); the same map goes back;
- orientation:     q_ned_frd = Q_NED_ENU * q_enu_flu * Q_FLU_FRD (Hamilton products), where
  Q_NED_ENU = quaternion_from_rpy(pi, 0, pi/2) and Q_FLU_FRD = quaternion_from_rpy(pi, 0, 0).

Both constant quaternions are half turns, so the orientation map is its own inverse. In Euler
angles it reads phi_ned = phi, theta_ned = -theta, psi_ned = pi/2 - psi: a vehicle level with
psi = 0 in the plant faces East, which is yaw = +90 deg in NED. Quaternions are (w, x, y, z);
q and -q are the same attitude, and state_to_ned picks the one with w >= 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadcosim.contract import VehicleState

_HALF_SQRT2 = math.sqrt(0.5)
Q_NED_ENU = np.array([0.0, _HALF_SQRT2, _HALF_SQRT2, 0.0])
"""Rotation between ENU and NED: +pi/2 about z, then +pi about the new x (w, x, y, z)."""
Q_FLU_FRD = np.array([0.0, 1.0, 0.0, 0.0])
"""Rotation between body FLU and body FRD: +pi about x (w, x, y, z)."""
YAW_OFFSET_RAD = math.pi / 2.0
"""psi_ned = YAW_OFFSET_RAD - psi_enu."""


@dataclass(frozen=True, slots=True)
class NedState:
    """A vehicle state in MAVLink frames.

    position_m, velocity_m_s: (3,) in local NED; quaternion: (4,) w, x, y, z rotating body FRD
    into local NED; body_rates_rad_s: (3,) roll, pitch, yaw rates about body FRD x, y, z.
    """

    position_m: np.ndarray
    velocity_m_s: np.ndarray
    quaternion: np.ndarray
    body_rates_rad_s: np.ndarray


def enu_to_ned(vector: np.ndarray) -> np.ndarray:
    """World vector (3,) ENU -> NED: (x, y, z) -> (y, x, -z). Also NED -> ENU."""
    v = np.asarray(vector, dtype=float)
    return np.array([v[1], v[0], -v[2]])


ned_to_enu = enu_to_ned


def flu_to_frd(vector: np.ndarray) -> np.ndarray:
    """Body vector (3,) FLU -> FRD: (x, y, z) -> (x, -y, -z). Also FRD -> FLU."""
    v = np.asarray(vector, dtype=float)
    return np.array([v[0], -v[1], -v[2]])


frd_to_flu = flu_to_frd


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of two quaternions (w, x, y, z)."""
    aw, ax, ay, az = (float(v) for v in a)
    bw, bx, by, bz = (float(v) for v in b)
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def normalized_quaternion(q: np.ndarray) -> np.ndarray:
    """q (4,) scaled to unit norm; ValueError if it is not finite or has (near) zero norm."""
    q = np.asarray(q, dtype=float)
    norm = float(np.linalg.norm(q))
    if not math.isfinite(norm) or norm < 1e-6:
        raise ValueError(f"quaternion must be finite and non-zero, got {q.tolist()}")
    return q / norm


def positive_scalar(q: np.ndarray) -> np.ndarray:
    """The one of q, -q (the same rotation) whose w component is >= 0."""
    q = np.asarray(q, dtype=float)
    return -q if q[0] < 0.0 else q


def euler_to_quaternion(euler_rad: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (phi, theta, psi) [rad] -> unit quaternion (w, x, y, z) of Rz Ry Rx."""
    phi, theta, psi = (0.5 * float(v) for v in euler_rad)
    cr, sr = math.cos(phi), math.sin(phi)
    cp, sp = math.cos(theta), math.sin(theta)
    cy, sy = math.cos(psi), math.sin(psi)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def quaternion_to_euler(q: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) -> ZYX Euler angles (phi, theta, psi) [rad].

    phi, psi in (-pi, pi], theta in [-pi/2, pi/2]; q need not be exactly unit.
    """
    w, x, y, z = normalized_quaternion(q)
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = math.asin(min(max(2.0 * (w * y - z * x), -1.0), 1.0))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.array([phi, theta, psi])


def quaternion_to_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of quaternion q (w, x, y, z): body vector -> parent-frame vector."""
    w, x, y, z = normalized_quaternion(q)
    return np.array(
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ]
    )


def orientation_enu_flu_to_ned_frd(q_enu_flu: np.ndarray) -> np.ndarray:
    """Attitude quaternion body FLU -> world ENU into body FRD -> local NED (MAVROS convention).

    The map is its own inverse, so it also converts NED/FRD back to ENU/FLU.
    """
    return quaternion_multiply(quaternion_multiply(Q_NED_ENU, q_enu_flu), Q_FLU_FRD)


orientation_ned_frd_to_enu_flu = orientation_enu_flu_to_ned_frd


def yaw_enu_to_ned(yaw_rad: float) -> float:
    """Heading [rad] from ENU (0 = East, counter-clockwise) to NED (0 = North, clockwise).

    Not wrapped, so the map is exactly its own inverse (up to rounding).
    """
    return YAW_OFFSET_RAD - float(yaw_rad)


yaw_ned_to_enu = yaw_enu_to_ned


def wrap_angle(angle_rad: float) -> float:
    """Angle [rad] wrapped into (-pi, pi]."""
    wrapped = math.remainder(float(angle_rad), 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def state_to_ned(state: VehicleState) -> NedState:
    """Plant state (world ENU, body FLU, ZYX Euler) -> MAVLink local NED / body FRD (w >= 0)."""
    q_enu_flu = euler_to_quaternion(state.euler_rad)
    return NedState(
        position_m=enu_to_ned(state.position_m),
        velocity_m_s=enu_to_ned(state.velocity_m_s),
        quaternion=positive_scalar(orientation_enu_flu_to_ned_frd(q_enu_flu)),
        body_rates_rad_s=flu_to_frd(state.body_rates_rad_s),
    )


def ned_to_state(ned: NedState) -> VehicleState:
    """MAVLink local NED / body FRD state -> plant state (psi wrapped into (-pi, pi])."""
    q_enu_flu = orientation_ned_frd_to_enu_flu(normalized_quaternion(ned.quaternion))
    return VehicleState(
        position_m=ned_to_enu(ned.position_m),
        velocity_m_s=ned_to_enu(ned.velocity_m_s),
        euler_rad=quaternion_to_euler(q_enu_flu),
        body_rates_rad_s=frd_to_flu(ned.body_rates_rad_s),
    )


def world_to_body(q_parent_body: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """A parent-frame vector (3,) expressed in the body frame of attitude q (R^T v)."""
    return quaternion_to_rotation(q_parent_body).T @ np.asarray(vector, dtype=float)


def body_to_world(q_parent_body: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """A body-frame vector (3,) of attitude q expressed in the parent frame (R v)."""
    return quaternion_to_rotation(q_parent_body) @ np.asarray(vector, dtype=float)
