"""The flight controller's sensors from the plant's state: gyro, accelerometer, attitude and
barometer in the frame and units Betaflight's SITL reads (link/firmware/sitl_wire.py).

The FC is mounted turned (motors.FC_MOUNT_YAW_RAD) against the body; its frame is FLU like
the body's: x forward, y left, z up. Betaflight's own axes are those (roll right, pitch
nose-down and yaw counter-clockwise are positive rates); the packet carries the rates as FRD
(x, -y, -z: the SITL negates y and z back), the specific force negated, and the attitude as
the FC frame's FRD rotation into a z-down world (FLIP_Y_Z). The plant gives velocity, not
acceleration: the accelerometer's specific force is f = R^T (dv/dt + g e_z), dv/dt the
velocity's difference over the last step (the step's mean acceleration; at rest f = +g along
FC z). Optional seeded white noise and a
constant bias on the gyro and accelerometer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadcosim.contract import VehicleState
from quadcosim.link.firmware.motors import FC_MOUNT_YAW_RAD
from quadcosim.link.firmware.sitl_wire import StatePacket

SEA_LEVEL_PA = 101325.0
"""ISA pressure at the world's z = 0 [Pa]."""
BARO_EXPONENT = 5.25588
BARO_LAPSE_PER_M = 2.25577e-5


def pressure_pa(altitude_m: float) -> float:
    """ISA troposphere pressure [Pa] at altitude_m above the world's origin."""
    return SEA_LEVEL_PA * (1.0 - BARO_LAPSE_PER_M * altitude_m) ** BARO_EXPONENT


def rotation_zyx(euler_rad: np.ndarray) -> np.ndarray:
    """Body-to-world rotation (3, 3) of ZYX Euler angles (phi, theta, psi) [rad]."""
    phi, theta, psi = (float(a) for a in euler_rad)
    cf, sf, ct, st, cp, sp = (
        math.cos(phi),
        math.sin(phi),
        math.cos(theta),
        math.sin(theta),
        math.cos(psi),
        math.sin(psi),
    )
    return np.array(
        [
            [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
            [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
            [-st, ct * sf, ct * cf],
        ]
    )


def rotation_z(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


FC_IN_BODY = rotation_z(FC_MOUNT_YAW_RAD)
"""The FC frame's axes in the body frame (columns): v_body = FC_IN_BODY @ v_fc."""
FLIP_Y_Z = np.diag([1.0, -1.0, -1.0])
"""FLU <-> FRD (and z-up <-> z-down world): the SITL's quaternion is an FRD frame in a z-down
world. Its simulator build reads the quaternion with rMat[2][0] and rMat[1][0] negated
(src/main/flight/imu.c, imuComputeRotationMatrix), so that frame's pitch and yaw come out
negated: Betaflight's pitch positive nose down, heading positive clockwise."""


def quaternion_wxyz(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (3, 3)."""
    m = rotation
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = ((m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s)
    sign = -1.0 if q[0] < 0.0 else 1.0
    return tuple(sign * float(v) for v in q)  # type: ignore[return-value]


def fc_euler_rad(rotation_fc: np.ndarray) -> tuple[float, float, float]:
    """ZYX (roll, pitch, yaw) [rad] of the FC frame's rotation into the world, as Betaflight
    reads its attitude (roll = atan2(r21, r22), pitch = asin(-r20))."""
    r = rotation_fc
    pitch = math.asin(min(max(-float(r[2, 0]), -1.0), 1.0))
    return math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])


@dataclass(frozen=True)
class ImuNoise:
    """Seeded white noise (standard deviations) and constant biases of the sensors."""

    gyro_std_rad_s: float = 0.0
    accel_std_m_s2: float = 0.0
    gyro_bias_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_bias_m_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int = 0


class Imu:
    """Makes each state packet from the plant's state (see the module's docstring)."""

    def __init__(self, gravity_m_s2: float, step_s: float, noise: ImuNoise | None = None) -> None:
        self.gravity_m_s2 = gravity_m_s2
        self.step_s = step_s
        self.noise = noise or ImuNoise()
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.noise.seed)
        self._last_velocity: np.ndarray | None = None

    def packet(self, timestamp_s: float, state: VehicleState) -> StatePacket:
        """The fdm_packet for `state` at timestamp_s [s]; the first after reset() (or with a
        held plant: the same state again) reads zero acceleration."""
        velocity = np.asarray(state.velocity_m_s, float)
        last = self._last_velocity
        accel = np.zeros(3) if last is None else (velocity - last) / self.step_s
        self._last_velocity = velocity.copy()
        body = rotation_zyx(state.euler_rad)
        fc = body @ FC_IN_BODY
        rates_fc = FC_IN_BODY.T @ np.asarray(state.body_rates_rad_s, float)
        force_fc = fc.T @ (accel + np.array([0.0, 0.0, self.gravity_m_s2]))
        rates_fc, force_fc = self._measured(rates_fc, force_fc)
        x, y, z = (float(v) for v in state.position_m)
        return StatePacket(
            timestamp_s,
            (float(rates_fc[0]), -float(rates_fc[1]), -float(rates_fc[2])),
            (-float(force_fc[0]), -float(force_fc[1]), -float(force_fc[2])),
            quaternion_wxyz(FLIP_Y_Z @ fc @ FLIP_Y_Z),
            (float(velocity[0]), float(velocity[1]), float(velocity[2])),
            (x, y, z),
            pressure_pa(z),
        )

    def _measured(self, rates: np.ndarray, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        noise = self.noise
        if noise.gyro_std_rad_s > 0.0:
            rates = rates + self._rng.normal(0.0, noise.gyro_std_rad_s, 3)
        if noise.accel_std_m_s2 > 0.0:
            force = force + self._rng.normal(0.0, noise.accel_std_m_s2, 3)
        return rates + np.asarray(noise.gyro_bias_rad_s), force + np.asarray(noise.accel_bias_m_s2)
