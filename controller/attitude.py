"""From a desired acceleration to thrust and attitude, and the inner attitude loop to torques."""

from __future__ import annotations

import math
from collections.abc import Sequence

from quadcosim.controller.config import AttitudeGains
from quadcosim.controller.linear_model import euler_rates
from quadcosim.vehicle import VehicleParams

MIN_THRUST_FRACTION = 1e-3
"""The vertical part of the desired thrust is kept >= this fraction of the weight, so the desired
attitude stays defined when the loop asks for free fall (or less)."""


def thrust_and_attitude(
    accel_m_s2: Sequence[float],
    yaw_rad: float,
    euler_rad: Sequence[float],
    params: VehicleParams,
    max_tilt_rad: float,
) -> tuple[float, float, float]:
    """Total thrust U1 [N] and desired roll, pitch [rad] that produce a world acceleration.

    accel_m_s2: desired world acceleration (x, y, z) [m/s^2]; yaw_rad: desired yaw; euler_rad:
    the current (phi, theta, psi) [rad], floats or an array (3,).
    The thrust vector T = m (a + g e_z) fixes the desired body z axis; roll and pitch follow for
    the desired yaw (ZYX). The tilt is limited to max_tilt_rad by shrinking the horizontal part
    of T. U1 is T projected on the *current* body z axis (tilt compensation: while the vehicle
    is not yet tilted as wanted, it does not push in the wrong direction).
    """
    m, g = params.mass_kg, params.gravity_m_s2
    ax, ay, az = accel_m_s2
    tx, ty, tz = m * ax, m * ay, m * (az + g)
    min_tz = MIN_THRUST_FRACTION * m * g
    if tz < min_tz:
        tz = min_tz
    horizontal = math.hypot(tx, ty)
    limit = tz * math.tan(max_tilt_rad)
    if horizontal > limit:
        tx, ty = tx * limit / horizontal, ty * limit / horizontal
    cpsi, spsi = math.cos(yaw_rad), math.sin(yaw_rad)
    norm = math.sqrt(tx * tx + ty * ty + tz * tz)
    sin_roll = (tx * spsi - ty * cpsi) / norm
    sin_roll = sin_roll if sin_roll < 1.0 else 1.0  # max(-1, min(1, .)), NaN included
    roll = math.asin(sin_roll if sin_roll > -1.0 else -1.0)
    pitch = math.atan2(tx * cpsi + ty * spsi, tz)
    phi, theta, psi = euler_rad
    cphi, sphi, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cpsi_now, spsi_now = math.cos(psi), math.sin(psi)
    thrust = (
        tx * (cphi * sth * cpsi_now + sphi * spsi_now)
        + ty * (cphi * sth * spsi_now - sphi * cpsi_now)
        + tz * (cphi * cth)
    )
    return (thrust if thrust > 0.0 else 0.0), roll, pitch


def wrap_angle(angle_rad: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


class AttitudeLoop:
    """PD on ZYX Euler angles (derivative on the measured angle rates) -> torques U2..U4 [N m]."""

    def __init__(self, gains: AttitudeGains, params: VehicleParams) -> None:
        self.inertia = (params.ixx_kg_m2, params.iyy_kg_m2, params.izz_kg_m2)
        self.set_gains(gains)

    def set_gains(self, gains: AttitudeGains) -> None:
        """kp = wn^2 [1/s^2], kd = 2 zeta wn [1/s] per axis from `gains` (at construction, and
        when a real-time flight changes them: controller/retune.py)."""
        wn = gains.natural_frequency_rad_s
        self.kp = tuple(w * w for w in wn)
        self.kd = tuple(2.0 * zeta * w for zeta, w in zip(gains.damping_ratio, wn, strict=True))

    def torques(
        self,
        angles_des_rad: Sequence[float],
        euler_rad: Sequence[float],
        body_rates_rad_s: Sequence[float],
        rates_des_rad_s: Sequence[float] = (0.0, 0.0, 0.0),
        accel_ff_rad_s2: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> tuple[float, float, float]:
        """U2, U3, U4 [N m] for desired (phi, theta, psi) [rad], optional desired Euler rates
        [rad/s] and angular-acceleration feed-forward [rad/s^2]; the measured ZYX angles [rad]
        and body rates (p, q, r) [rad/s] as floats or arrays (3,). The yaw error is wrapped."""
        phi_dot, theta_dot, psi_dot = euler_rates(euler_rad, body_rates_rad_s)
        phi, theta, psi = euler_rad
        roll_des, pitch_des, yaw_des = angles_des_rad
        roll_rate_des, pitch_rate_des, yaw_rate_des = rates_des_rad_s
        roll_ff, pitch_ff, yaw_ff = accel_ff_rad_s2
        (ix, iy, iz), (kp_x, kp_y, kp_z), (kd_x, kd_y, kd_z) = self.inertia, self.kp, self.kd
        return (
            ix * (kp_x * (roll_des - phi) + kd_x * (roll_rate_des - phi_dot) + roll_ff),
            iy * (kp_y * (pitch_des - theta) + kd_y * (pitch_rate_des - theta_dot) + pitch_ff),
            iz * (kp_z * wrap_angle(yaw_des - psi) + kd_z * (yaw_rate_des - psi_dot) + yaw_ff),
        )
