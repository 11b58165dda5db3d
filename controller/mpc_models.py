"""The two MPC prediction models, each with its weights and limits: the full 12-state hover model
(controllers B, D) and the same model with the attitude loop closed (cascade outer loop, C)."""

from __future__ import annotations

import numpy as np

from quadcosim.controller.attitude import AttitudeLoop
from quadcosim.controller.config import ControllerConfig, MpcSettings
from quadcosim.controller.linear_model import (
    ANGLE_RATE_ROWS,
    ANGLE_ROWS,
    discretize_zoh,
    hover_model,
)
from quadcosim.controller.mpc import MpcModel, riccati_terminal
from quadcosim.vehicle import VehicleParams


def rotor_from_input(vehicle: VehicleParams) -> np.ndarray:
    """(4, 4) matrix giving rotor thrusts f1..f4 from U1..U4 (inverse of the plant's mixing)."""
    arm, k = vehicle.arm_length_m, vehicle.torque_coeff_m
    mixing = np.array(
        [[1, 1, 1, 1], [0, arm, 0, -arm], [-arm, 0, arm, 0], [k, -k, k, -k]], dtype=float
    )
    return np.linalg.inv(mixing)


def full_model(config: ControllerConfig) -> MpcModel:
    """12 states (linear_model.STATE_NAMES), inputs U1..U4, rotor limits 0 <= f_i <= f_max."""
    vehicle, settings = config.vehicle, config.mpc
    a, b = discretize_zoh(*hover_model(vehicle), config.control_period_s)
    q = _state_weight(settings)
    terminal = (
        riccati_terminal(a, b, q, np.diag(settings.r_terminal))
        if settings.terminal_cost
        else np.zeros_like(q)
    )
    return MpcModel(
        a,
        b,
        q,
        terminal,
        np.asarray(settings.r_increment, float),
        np.array([vehicle.hover_thrust_n, 0.0, 0.0, 0.0]),
        rotor_from_input(vehicle),
        np.zeros(4),
        np.full(4, vehicle.max_rotor_thrust_n),
    )


def cascade_model(config: ControllerConfig) -> MpcModel:
    """The cascade's outer-loop model: the 12 states of `full_model` with the inner attitude loop
    closed, inputs (U1 [N], phi_cmd, theta_cmd, psi_cmd [rad]).

    The inner loop is exactly the sampled attitude PD of AttitudeLoop, tau = I (kp (cmd - angle)
    - kd angle_rate), held over the step like the torques of the full model, so the outer MPC
    predicts what its commands do. Limits: 0 <= U1 <= 4 f_max, |phi_cmd|, |theta_cmd| <= the
    position loop's tilt limit, yaw free.
    """
    vehicle, settings = config.vehicle, config.mpc
    a, b = discretize_zoh(*hover_model(vehicle), config.control_period_s)
    loop = AttitudeLoop(config.attitude, vehicle)
    gain_cmd = np.zeros((3, 3))
    gain_state = np.zeros((3, 12))
    for axis, (angle_row, rate_row) in enumerate(zip(ANGLE_ROWS, ANGLE_RATE_ROWS, strict=True)):
        inertia = loop.inertia[axis]
        gain_cmd[axis, axis] = inertia * loop.kp[axis]
        gain_state[axis, angle_row] = inertia * loop.kp[axis]
        gain_state[axis, rate_row] = inertia * loop.kd[axis]
    b_thrust, b_torque = b[:, :1], b[:, 1:]
    a_closed = a - b_torque @ gain_state
    b_closed = np.hstack([b_thrust, b_torque @ gain_cmd])
    q = _state_weight(settings)
    r_terminal = np.diag([settings.r_terminal[0], *([settings.r_terminal_angle] * 3)])
    terminal = (
        riccati_terminal(a_closed, b_closed, q, r_terminal)
        if settings.terminal_cost
        else np.zeros_like(q)
    )
    tilt = config.position_pid.max_tilt_rad
    return MpcModel(
        a_closed,
        b_closed,
        q,
        terminal,
        np.asarray(settings.r_increment, float),
        np.array([vehicle.hover_thrust_n, 0.0, 0.0, 0.0]),
        np.eye(4),
        np.array([0.0, -tilt, -tilt, -np.inf]),
        np.array([4.0 * vehicle.max_rotor_thrust_n, tilt, tilt, np.inf]),
    )


def _state_weight(settings: MpcSettings) -> np.ndarray:
    """Diagonal stage weight Q (12, 12) in linear_model.STATE_NAMES order."""
    diagonal: list[float] = []
    for axis in range(3):
        diagonal += [settings.q_position[axis], settings.q_velocity[axis]]
    for axis in range(3):
        diagonal += [settings.q_angle[axis], settings.q_angle_rate[axis]]
    return np.diag(diagonal)
