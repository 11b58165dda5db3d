"""Controller A: pure PID — fuzzy-adaptive position PID, thrust/attitude inversion, attitude PD."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from quadcosim.contract import Command, ReferencePreview, VehicleState
from quadcosim.controller.attitude import AttitudeLoop, thrust_and_attitude
from quadcosim.controller.clock import StepClock
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.controller.position_loop import PositionLoop
from quadcosim.timing.work import KernelWork, StepWork

FEEDFORWARD_ROWS = 3
"""Reference rows the attitude feed-forward differences (acceleration at t, t + Ts, t + 2 Ts)."""


class AttitudeSetpoint(NamedTuple):
    """What the position loop hands the attitude loop: thrust U1 [N], desired (roll, pitch,
    yaw) [rad], and the feed-forward Euler rates [rad/s] and accelerations [rad/s^2]."""

    thrust_n: float
    angles_rad: tuple[float, float, float]
    rates_ff_rad_s: tuple[float, float, float]
    accel_ff_rad_s2: tuple[float, float, float]


class PidController:
    """Pure PID (A). `fuzzy=None` keeps the gains at K0 (a fixed-gain PID).

    fusion_weight: the position loop's fuzzy call also gives alpha (the parallel controller's
    PID channel).
    """

    name = "pid"

    def __init__(
        self, config: ControllerConfig, fuzzy: FuzzyTable | None, fusion_weight: bool = False
    ) -> None:
        self.config = config
        self.preview_steps = config.preview_steps
        self.position = PositionLoop(config, fuzzy, fusion_weight)
        self.attitude = AttitudeLoop(config.attitude, config.vehicle)
        self.clock = StepClock(config.control_period_s)
        lookups = 0 if fuzzy is None else 3 + int(fusion_weight)
        self.kernels = KernelWork(
            position_pid=1, fuzzy_lookups=lookups, thrust_attitude=1, attitude_loop=1
        )
        """The fixed-cost work of one thrust_torque: the position loop, its fuzzy look-ups (one
        per axis, one more for alpha), thrust and attitude, the attitude loop."""
        self.step_work = StepWork(self.kernels)
        """The work of every update (timing.work; the mixer after it is not in it)."""

    def reset(self) -> None:
        self.position.reset()
        self.clock.reset()

    def thrust_torque(
        self, t_s: float, state: VehicleState, reference: ReferencePreview
    ) -> tuple[float, float, float, float]:
        """U1 [N], U2..U4 [N m] of the PID channel for this step (advances the PID's clock and
        integrators): the position loop's setpoint, then the attitude loop's torques."""
        setpoint = self.attitude_setpoint(t_s, state, reference)
        u2, u3, u4 = self.setpoint_torques(setpoint, state)
        return setpoint.thrust_n, u2, u3, u4

    def attitude_setpoint(
        self, t_s: float, state: VehicleState, reference: ReferencePreview
    ) -> AttitudeSetpoint:
        """The position loop's part of a step (the position task on a flight computer): the
        thrust U1 [N] and the attitude the attitude loop is to track (advances the PID's clock
        and integrators)."""
        dt = self.clock.advance(t_s)
        accel = self.position.acceleration(state, reference, dt)
        yaw = float(reference.yaw_rad[0])
        config = self.config
        thrust, roll, pitch = thrust_and_attitude(
            accel, yaw, state.euler_rad.tolist(), config.vehicle, config.position_pid.max_tilt_rad
        )
        rates_ff, accel_ff = self._attitude_feedforward(reference)
        return AttitudeSetpoint(thrust, (roll, pitch, yaw), rates_ff, accel_ff)

    def setpoint_torques(
        self, setpoint: AttitudeSetpoint, state: VehicleState
    ) -> tuple[float, float, float]:
        """The attitude loop's part (the attitude task): torques U2..U4 [N m] tracking
        `setpoint` from the measured attitude and rates of `state`."""
        return self.attitude.torques(
            setpoint.angles_rad,
            state.euler_rad.tolist(),
            state.body_rates_rad_s.tolist(),
            setpoint.rates_ff_rad_s,
            setpoint.accel_ff_rad_s2,
        )

    def _attitude_feedforward(
        self, reference: ReferencePreview
    ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Roll/pitch rate [rad/s] and acceleration [rad/s^2] the reference needs (hover model:
        phi = -a_y/g, theta = a_x/g), from jerk and snap by one-sided differences over preview
        rows 0..2; the yaw rate is the reference's."""
        yaw_rate = float(reference.yaw_rate_rad_s[0])
        if not self.config.position_pid.attitude_feedforward or len(reference) < FEEDFORWARD_ROWS:
            return (0.0, 0.0, yaw_rate), (0.0, 0.0, 0.0)
        (ax0, ay0, _), (ax1, ay1, _), (ax2, ay2, _) = reference.acceleration_m_s2[
            :FEEDFORWARD_ROWS
        ].tolist()
        ts, g = self.config.control_period_s, self.config.vehicle.gravity_m_s2
        two_ts, ts_sq = 2.0 * ts, ts * ts
        jerk_x = (-3.0 * ax0 + 4.0 * ax1 - ax2) / two_ts
        jerk_y = (-3.0 * ay0 + 4.0 * ay1 - ay2) / two_ts
        snap_x = (ax0 - 2.0 * ax1 + ax2) / ts_sq
        snap_y = (ay0 - 2.0 * ay1 + ay2) / ts_sq
        return (-jerk_y / g, jerk_x / g, yaw_rate), (-snap_y / g, snap_x / g, 0.0)

    def last_error(self) -> tuple[list[float], list[float]]:
        """The position error e = p_ref - p [m] and its rate [m/s] (x, y, z) of the last step."""
        return self.position.last_error, self.position.last_error_rate

    def error_norm_m(self) -> float:
        """|e| = |p_ref - p| [m] of the last step."""
        return self.position.error_norm_m

    def fusion_weight(self) -> float:
        """The fuzzy fusion weight alpha of the last step (NaN unless built with
        fusion_weight=True): the same fuzzy call that adapts the gains gives it, at |e|."""
        return self.position.alpha

    def mean_gains(self) -> tuple[float, float, float]:
        """(Kp, Ki, Kd) of the last step, averaged over the three axes."""
        return self.position.mean_gains()

    def update(self, t_s: float, state: VehicleState, reference: ReferencePreview) -> Command:
        u = self.thrust_torque(t_s, state, reference)
        return Command(np.array(u), math.nan, False, 0.0, self.position.mean_gains())
