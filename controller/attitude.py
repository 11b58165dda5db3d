"""From a desired acceleration to thrust and attitude, and the inner attitude loop to torques."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from quadcosim.controller.config import AttitudeGains
from quadcosim.controller.linear_model import euler_rates
from quadcosim.vehicle import VehicleParams


def thrust_and_attitude(
    accel_m_s2: Sequence[float],
    yaw_rad: float,
    euler_rad: np.ndarray,
    params: VehicleParams,
    max_tilt_rad: float,
) -> tuple[float, float, float]:
    """Total thrust U1 [N] and desired roll, pitch [rad] that produce a world acceleration.

    The thrust vector T = m (a + g e_z) fixes the desired body z axis; roll and pitch follow for
    the desired yaw (ZYX). The tilt is limited to max_tilt_rad by shrinking the horizontal part
    of T. U1 is T projected on the *current* body z axis (tilt compensation: while the vehicle
    is not yet tilted as wanted, it does not push in the wrong direction).
    """
    m, g = params.mass_kg, params.gravity_m_s2
    tx, ty, tz = m * accel_m_s2[0], m * accel_m_s2[1], m * (accel_m_s2[2] + g)
    tz = max(tz, 1e-3 * m * g)
    horizontal = math.hypot(tx, ty)
    limit = tz * math.tan(max_tilt_rad)
    if horizontal > limit:
        tx, ty = tx * limit / horizontal, ty * limit / horizontal
    cpsi, spsi = math.cos(yaw_rad), math.sin(yaw_rad)
    norm = math.sqrt(tx * tx + ty * ty + tz * tz)
    roll = math.asin(max(-1.0, min(1.0, (tx * spsi - ty * cpsi) / norm)))
    pitch = math.atan2(tx * cpsi + ty * spsi, tz)
    phi, theta, psi = euler_rad.tolist()
    cphi, sphi, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cpsi_now, spsi_now = math.cos(psi), math.sin(psi)
    b3 = (
        cphi * sth * cpsi_now + sphi * spsi_now,
        cphi * sth * spsi_now - sphi * cpsi_now,
        cphi * cth,
    )
    thrust = max(0.0, tx * b3[0] + ty * b3[1] + tz * b3[2])
    return thrust, roll, pitch


def wrap_angle(angle_rad: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


class AttitudeLoop:
    """PD on ZYX Euler angles (derivative on the measured angle rates) -> torques U2..U4 [N m]."""

    def __init__(self, gains: AttitudeGains, params: VehicleParams) -> None:
        self.inertia = (params.ixx_kg_m2, params.iyy_kg_m2, params.izz_kg_m2)
        wn = gains.natural_frequency_rad_s
        self.kp = tuple(w * w for w in wn)
        self.kd = tuple(2.0 * zeta * w for zeta, w in zip(gains.damping_ratio, wn, strict=True))

    def torques(
        self,
        angles_des_rad: tuple[float, float, float],
        euler_rad: np.ndarray,
        body_rates_rad_s: np.ndarray,
        rates_des_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
        accel_ff_rad_s2: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> list[float]:
        """U2, U3, U4 for desired (phi, theta, psi), optional desired Euler rates [rad/s] and
        angular-acceleration feed-forward [rad/s^2]."""
        rates = euler_rates(euler_rad, body_rates_rad_s)
        angles = euler_rad.tolist()
        out = []
        for axis in range(3):
            error = angles_des_rad[axis] - angles[axis]
            if axis == 2:
                error = wrap_angle(error)
            accel = (
                self.kp[axis] * error
                + self.kd[axis] * (rates_des_rad_s[axis] - rates[axis])
                + accel_ff_rad_s2[axis]
            )
            out.append(self.inertia[axis] * accel)
        return out
