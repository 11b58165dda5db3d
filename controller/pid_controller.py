"""Controller A: pure PID — fuzzy-adaptive position PID, thrust/attitude inversion, attitude PD."""

from __future__ import annotations

import numpy as np

from quadcosim.contract import Command, ReferencePreview, VehicleState
from quadcosim.controller.attitude import AttitudeLoop, thrust_and_attitude
from quadcosim.controller.clock import StepClock
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.controller.position_loop import PositionLoop


class PidController:
    """Pure PID (A). `fuzzy=None` keeps the gains at K0 (a fixed-gain PID)."""

    name = "pid"

    def __init__(self, config: ControllerConfig, fuzzy: FuzzyTable | None) -> None:
        self.config = config
        self.preview_steps = config.preview_steps
        self.position = PositionLoop(config, fuzzy)
        self.attitude = AttitudeLoop(config.attitude, config.vehicle)
        self.clock = StepClock(config.control_period_s)

    def reset(self) -> None:
        self.position.reset()
        self.clock.reset()

    def thrust_torque(
        self, t_s: float, state: VehicleState, reference: ReferencePreview
    ) -> np.ndarray:
        """U1..U4 of the PID channel for this step (advances the PID's clock and integrators)."""
        dt = self.clock.advance(t_s)
        accel = self.position.acceleration(state, reference, dt)
        yaw = float(reference.yaw_rad[0])
        thrust, roll, pitch = thrust_and_attitude(
            accel, yaw, state.euler_rad, self.config.vehicle, self.config.position_pid.max_tilt_rad
        )
        rates_ff, accel_ff = self._attitude_feedforward(reference)
        torques = self.attitude.torques(
            (roll, pitch, yaw), state.euler_rad, state.body_rates_rad_s, rates_ff, accel_ff
        )
        return np.array([thrust, torques[0], torques[1], torques[2]])

    def _attitude_feedforward(
        self, reference: ReferencePreview
    ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Roll/pitch rate and acceleration the reference needs (hover model: phi = -a_y/g,
        theta = a_x/g), from jerk and snap by one-sided differences over preview rows 0..2."""
        if not self.config.position_pid.attitude_feedforward or len(reference) < 3:
            return (0.0, 0.0, float(reference.yaw_rate_rad_s[0])), (0.0, 0.0, 0.0)
        a0, a1, a2 = reference.acceleration_m_s2[:3].tolist()
        ts, g = self.config.control_period_s, self.config.vehicle.gravity_m_s2
        jerk_x, jerk_y = ((-3.0 * a0[i] + 4.0 * a1[i] - a2[i]) / (2.0 * ts) for i in (0, 1))
        snap_x, snap_y = ((a0[i] - 2.0 * a1[i] + a2[i]) / (ts * ts) for i in (0, 1))
        return (
            (-jerk_y / g, jerk_x / g, float(reference.yaw_rate_rad_s[0])),
            (-snap_y / g, snap_x / g, 0.0),
        )

    def last_error(self) -> tuple[list[float], list[float]]:
        """The position error e = p_ref - p [m] and its rate [m/s] (x, y, z) of the last step."""
        return self.position.last_error, self.position.last_error_rate

    def mean_gains(self) -> tuple[float, float, float]:
        """(Kp, Ki, Kd) of the last step, averaged over the three axes."""
        return self.position.mean_gains()

    def update(self, t_s: float, state: VehicleState, reference: ReferencePreview) -> Command:
        u = self.thrust_torque(t_s, state, reference)
        return Command(u, gains=self.mean_gains())
