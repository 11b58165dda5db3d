"""The offset-free MPC's disturbance model, its observer and its target calculation.

Disturbances (DISTURBANCE_NAMES), each taken constant over the prediction horizon: the rigid
body's translational and yaw dynamics as the observer sees them are
    a = s (U1 / m) z_b - g e_z + (d_x, d_y, 0),    r_dot = (U4 + (Ixx - Iyy) p q) / Izz + d_yaw
with m, I the nominal vehicle's, z_b the body z axis in the world frame, and
    d_x, d_y   horizontal world-frame accelerations [m/s^2] (an external force / mass)
    s          the thrust scale [-]: what the thrust really accelerates per newton, relative to
               the nominal mass (m / m_true for a mass error; a vertical force looks the same)
    d_yaw      the yaw angular acceleration beyond U4 / Izz [rad/s^2].
Four disturbances for the four tracked outputs x, y, z, psi. A vertical force and a thrust scale
cannot be told apart at hover; the vertical one is a thrust scale because a mass error is one,
and so the horizontal share of that error follows the tilt, as it does on the vehicle (with a
force d_z instead, the mass error's horizontal part, ~2 m/s^2 at 0.5 rad, changed with every
tilt, and the MPC flew into it; docs/controllers.md, "Offset-free MPC").

Observer (DisturbanceObserver). The state is measured (all of it, no sensor noise in this bench),
so only the disturbances are left to estimate. Each step gives a measurement of all four from
the last step's velocity and yaw-rate change, the input U applied over it and the body z axis
averaged over it (the rigid body's equations, not the hover linearisation):
    s_m = (a_z + g) / ((U1 / m) z_b,z),   (d_x, d_y)_m = (a_x, a_y) - s_m (U1 / m) (z_b,x, z_b,y)
with a = (v_k - v_{k-1}) / Ts (s_m is skipped while (U1 / m) z_b,z < MIN_THRUST_FRACTION g), and
filters each (d standing for any of the four, d_meas its measurement):
    d_k = lambda d_{k-1} + (1 - lambda) d_meas,k,     lambda = exp(-Ts / tau)
so constant disturbances are found with the estimate error decaying by lambda per step. This is
the steady-state Kalman filter of each disturbance as a random walk (variance q per step)
measured in white noise (variance r), for q / r = (1 - lambda)^2 / lambda; tau is the design
parameter. The rigid body's equations rather than the linear model's: in the catch-up from rest
the vehicle tilts to ~1 rad, where the linear model is off by several m/s^2; an observer on it
took that error for a disturbance and made the MPC diverge on the mismatch scenario.

Target calculation. The MPC's model is linear about hover, so the estimate is handed to it as
the disturbance d_m of that model whose equilibrium is the plant's: the thrust must supply
T = (-d_x, -d_y, g) per unit mass, i.e. the tilt theta_t = atan2(T_x, T_z),
phi_t = asin(-T_y / |T|) (yaw 0, as the model) and U1 / m = |T| / s, so
    d_m = (-g theta_t, g phi_t, g - |T| / s, d_yaw)          (model_disturbance)
(equal to (d_x, d_y, (s - 1) g, d_yaw) to first order). Then steady_state_target gives the state
and input shift (T_x, T_u) of that equilibrium at the reference's position and yaw, from the
model's own steady-state equations; with it the model, the estimate and the plant agree at the
plant's equilibrium, which is what makes the closed loop offset-free there.
"""

from __future__ import annotations

import math

import numpy as np

from quadcosim.contract import VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.linear_model import (
    ANGLE_ROWS,
    N_STATES,
    POSITION_ROWS,
    VELOCITY_ROWS,
    discretize_zoh,
    hover_model,
)
from quadcosim.controller.mpc import MpcModel

DISTURBANCE_NAMES = ("accel_x", "accel_y", "thrust_scale", "yaw_accel")
N_DISTURBANCES = len(DISTURBANCE_NAMES)
NOMINAL = (0.0, 0.0, 1.0, 0.0)
"""The estimate before any measurement: no force, the nominal thrust."""
MIN_THRUST_FRACTION = 0.2
"""Below this fraction of g of vertical thrust acceleration the thrust scale is not measured."""
YAW_RATE_ROW = 11
TRACKED_ROWS = (*POSITION_ROWS, ANGLE_ROWS[2])
"""The tracked outputs x, y, z, psi: as many as disturbances and as inputs."""


def disturbance_input(config: ControllerConfig) -> np.ndarray:
    """B_d (12, 4): the exact ZOH over one control period of the linear model's disturbances
    d_m (model_disturbance): accelerations on vx, vy, vz and on the yaw rate.

    The same for the full and the cascade model: inside a step the torques are held, so the
    disturbance acts on the open-loop hover dynamics (linear_model.hover_model)."""
    a_c, _ = hover_model(config.vehicle)
    entry = np.zeros((N_STATES, N_DISTURBANCES))
    for column, row in enumerate((*VELOCITY_ROWS, YAW_RATE_ROW)):
        entry[row, column] = 1.0
    return discretize_zoh(a_c, entry, config.control_period_s)[1]


def observer_eigenvalues(config: ControllerConfig) -> np.ndarray:
    """lambda (4,): the per-step decay of each disturbance's estimate error, exp(-Ts / tau)."""
    tau = config.offset_free.observer_time_constant_s
    return np.full(N_DISTURBANCES, math.exp(-config.control_period_s / tau))


def steady_state_target(model: MpcModel) -> tuple[np.ndarray, np.ndarray]:
    """(T_x (n, nd), T_u (m, nd)): the shift of the model's steady state and of its input that
    a disturbance d needs with the tracked outputs (TRACKED_ROWS) unchanged.

    They solve, for every d, the steady-state equations of the augmented model
        (A - I) dx + B du = -B_d d,    dx_i = 0 for the tracked rows i,
    so x_ref + T_x d, U_eq + T_u d is an equilibrium of the model under d at the reference's
    position and yaw (for the full model: the tilt that cancels a horizontal d, the thrust that
    carries a vertical one, the yaw torque that holds a yaw one). Square and regular for both
    models (ValueError otherwise).
    """
    if model.disturbance is None:
        raise ValueError("steady_state_target: the model has no disturbance input")
    n, m = model.b.shape
    tracked = len(TRACKED_ROWS)
    selection = np.zeros((tracked, n))
    for row, state in enumerate(TRACKED_ROWS):
        selection[row, state] = 1.0
    lhs = np.block([[model.a - np.eye(n), model.b], [selection, np.zeros((tracked, m))]])
    if lhs.shape[0] != lhs.shape[1] or np.linalg.matrix_rank(lhs) < lhs.shape[0]:
        raise ValueError(
            f"steady_state_target: the target equations ({lhs.shape[0]} x {lhs.shape[1]}) are "
            "not square and regular; the tracked outputs need as many inputs"
        )
    nd = model.disturbance.shape[1]
    rhs = np.vstack([-model.disturbance, np.zeros((tracked, nd))])
    shift = np.linalg.solve(lhs, rhs)
    return shift[:n], shift[n:]


def model_disturbance(estimate: np.ndarray, gravity_m_s2: float) -> np.ndarray:
    """The linear model's disturbance d_m (4,) whose equilibrium is the rigid body's under the
    estimate (DISTURBANCE_NAMES) (module docstring, "Target calculation")."""
    ax, ay, scale, yaw = estimate.tolist()
    g = gravity_m_s2
    tx, ty = -ax, -ay
    norm = math.sqrt(tx * tx + ty * ty + g * g)
    pitch = math.atan2(tx, g)
    roll = math.asin(-ty / norm)
    return np.array([-g * pitch, g * roll, g - norm / scale, yaw])


class DisturbanceObserver:
    """Estimates d (DISTURBANCE_NAMES) step by step from the measured state and the input
    U1..U4 applied over the step before (module docstring for the recursion).

    config: the nominal vehicle and the control period; eigenvalues: lambda (4,) in [0, 1), the
    decay per step of each estimate error. Floats, not numpy: it runs every step.
    """

    def __init__(self, config: ControllerConfig, eigenvalues: np.ndarray) -> None:
        self.set_eigenvalues(eigenvalues)
        vehicle = config.vehicle
        self._ts = config.control_period_s
        self._g = vehicle.gravity_m_s2
        self._inverse_mass = 1.0 / vehicle.mass_kg
        self._izz = vehicle.izz_kg_m2
        self._ixx_minus_iyy = vehicle.ixx_kg_m2 - vehicle.iyy_kg_m2
        self.reset()

    def set_eigenvalues(self, eigenvalues: np.ndarray) -> None:
        """lambda (4,) in [0, 1) from now on (at construction, and when a real-time flight
        changes the time constant: controller/retune.py); the estimate is kept."""
        values = [float(v) for v in np.asarray(eigenvalues, float).ravel()]
        if len(values) != N_DISTURBANCES or not all(0.0 <= v < 1.0 for v in values):
            raise ValueError(
                f"DisturbanceObserver: need {N_DISTURBANCES} eigenvalues in [0, 1), got {values}"
            )
        self.eigenvalues = np.array(values)
        self._keep = values
        self._take = [1.0 - v for v in values]

    def reset(self) -> None:
        """Back to NOMINAL with no previous state: the next update only records its state."""
        self.estimate = np.array(NOMINAL)
        self._previous: tuple[list[float], list[float], list[float]] | None = None
        self._applied: list[float] | None = None

    def applied(self, inputs: np.ndarray) -> None:
        """The input U1..U4 [N, N m] (4,) the plant gets over the step from the last update."""
        self._applied = inputs.tolist()

    def measurement(self, state: VehicleState) -> list[float] | None:
        """The measured disturbances (DISTURBANCE_NAMES) for the state of this step, or None
        without a previous state and input; the thrust scale is NaN when the thrust is too
        small to measure it. Records the state for the next step."""
        velocity = state.velocity_m_s.tolist()
        body_z = _body_z(state.euler_rad.tolist())
        rates = state.body_rates_rad_s.tolist()
        previous, applied = self._previous, self._applied
        self._previous, self._applied = (velocity, body_z, rates), None
        if previous is None or applied is None:
            return None
        (vx0, vy0, vz0), (zx0, zy0, zz0), (p0, q0, r0) = previous
        (vx, vy, vz), (zx, zy, zz), (p, q, r) = velocity, body_z, rates
        ts, g = self._ts, self._g
        thrust = 0.5 * applied[0] * self._inverse_mass  # U1 / m, times the summed body z axes
        vertical = thrust * (zz0 + zz)
        accel_z = (vz - vz0) / ts + g
        if vertical >= MIN_THRUST_FRACTION * g:
            scale = accel_z / vertical
            horizontal = scale * thrust
        else:
            scale = math.nan
            horizontal = self.estimate[2] * thrust
        gyroscopic = self._ixx_minus_iyy * 0.25 * (p0 + p) * (q0 + q)
        return [
            (vx - vx0) / ts - horizontal * (zx0 + zx),
            (vy - vy0) / ts - horizontal * (zy0 + zy),
            scale,
            (r - r0) / ts - (applied[3] + gyroscopic) / self._izz,
        ]

    def update(self, state: VehicleState) -> np.ndarray:
        """The estimate after measuring this step's state (a new array each step).

        The first call after reset, or a call with no `applied` input since the last one,
        records the state and keeps the estimate."""
        measured = self.measurement(state)
        if measured is not None:
            keep, take = self._keep, self._take
            old = self.estimate.tolist()
            if math.isnan(measured[2]):
                measured[2] = old[2]
            self.estimate = np.array(
                [keep[i] * old[i] + take[i] * measured[i] for i in range(N_DISTURBANCES)]
            )
        return self.estimate


def _body_z(euler_rad: list[float]) -> tuple[float, float, float]:
    """The body z axis in the world frame for ZYX Euler angles (phi, theta, psi) [rad]."""
    phi, theta, psi = euler_rad
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    return (cphi * sth * cpsi + sphi * spsi, cphi * sth * spsi - sphi * cpsi, cphi * cth)
