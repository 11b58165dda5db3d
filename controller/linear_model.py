"""The MPC's prediction model: the quadrotor linearised about hover, discretised with ZOH.

State (paper eq. 1), world frame z up, ZYX Euler angles:
    x = [x, vx, y, vy, z, vz, phi, phi_dot, theta, theta_dot, psi, psi_dot]      (12,)
Input (deviation from hover): du = [U1 - m g, U2, U3, U4]                         (4,)
About hover at yaw 0: x_dd = g theta, y_dd = -g phi, z_dd = du1 / m,
phi_dd = U2 / Ixx, theta_dd = U3 / Iyy, psi_dd = U4 / Izz.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.vehicle import VehicleParams

STATE_NAMES = (
    "x",
    "vx",
    "y",
    "vy",
    "z",
    "vz",
    "phi",
    "phi_dot",
    "theta",
    "theta_dot",
    "psi",
    "psi_dot",
)
N_STATES = 12
N_INPUTS = 4
POSITION_ROWS = (0, 2, 4)
VELOCITY_ROWS = (1, 3, 5)
ANGLE_ROWS = (6, 8, 10)
ANGLE_RATE_ROWS = (7, 9, 11)


def hover_model(params: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time (A_c, B_c) of the hover linearisation, shapes (12, 12) and (12, 4)."""
    a = np.zeros((N_STATES, N_STATES))
    for pos, vel in zip(POSITION_ROWS, VELOCITY_ROWS, strict=True):
        a[pos, vel] = 1.0
    for angle, rate in zip(ANGLE_ROWS, ANGLE_RATE_ROWS, strict=True):
        a[angle, rate] = 1.0
    a[1, 8] = params.gravity_m_s2  # x_dd = g theta
    a[3, 6] = -params.gravity_m_s2  # y_dd = -g phi
    b = np.zeros((N_STATES, N_INPUTS))
    b[5, 0] = 1.0 / params.mass_kg
    b[7, 1] = 1.0 / params.ixx_kg_m2
    b[9, 2] = 1.0 / params.iyy_kg_m2
    b[11, 3] = 1.0 / params.izz_kg_m2
    return a, b


def discretize_zoh(a_c: np.ndarray, b_c: np.ndarray, ts_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation (A, B) for sample time ts_s [s]."""
    from scipy.linalg import expm  # imported here: a PID-only process never needs scipy

    n, m = b_c.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a_c
    block[:n, n:] = b_c
    phi = expm(block * ts_s)
    return phi[:n, :n], phi[:n, n:]


def euler_rates(
    euler_rad: Sequence[float], body_rates_rad_s: Sequence[float]
) -> tuple[float, float, float]:
    """ZYX Euler angle rates (phi_dot, theta_dot, psi_dot) [rad/s] from the ZYX angles
    (phi, theta, psi) [rad] and the body rates (p, q, r) [rad/s], floats or arrays (3,)."""
    phi, theta, _ = euler_rad
    p, q, r = body_rates_rad_s
    sphi, cphi = math.sin(phi), math.cos(phi)
    q_sin_r_cos = q * sphi + r * cphi
    return (p + q_sin_r_cos * math.tan(theta), q * cphi - r * sphi, q_sin_r_cos / math.cos(theta))


def state_vector(state: VehicleState) -> np.ndarray:
    """The 12-state vector (12,) of a measured state, in STATE_NAMES order."""
    x, y, z = state.position_m.tolist()
    vx, vy, vz = state.velocity_m_s.tolist()
    euler = state.euler_rad.tolist()
    phi_dot, theta_dot, psi_dot = euler_rates(euler, state.body_rates_rad_s.tolist())
    return np.array(
        [x, vx, y, vy, z, vz, euler[0], phi_dot, euler[1], theta_dot, euler[2], psi_dot]
    )


def reference_states(preview: ReferencePreview, gravity_m_s2: float, ts_s: float) -> np.ndarray:
    """Full 12-state reference (N, 12) for the preview rows, consistent with the linear model.

    Position and velocity come from the trajectory; roll and pitch are the tilts that produce the
    reference acceleration in the hover model (theta = a_x / g, phi = -a_y / g), yaw from the
    reference; angle rates are their finite differences over the preview (spacing ts_s).
    """
    rows = len(preview)
    ref = np.empty((rows, N_STATES))
    ref[:, 0:6:2] = preview.position_m  # POSITION_ROWS, as a slice (no fancy indexing)
    ref[:, 1:6:2] = preview.velocity_m_s  # VELOCITY_ROWS
    ref[:, 6] = -preview.acceleration_m_s2[:, 1] / gravity_m_s2
    ref[:, 8] = preview.acceleration_m_s2[:, 0] / gravity_m_s2
    ref[:, 10] = preview.yaw_rad
    for angle, rate in ((6, 7), (8, 9)):
        _derivative(ref[:, angle], ts_s, out=ref[:, rate])
    ref[:, 11] = preview.yaw_rate_rad_s
    return ref


def _derivative(values: np.ndarray, step_s: float, out: np.ndarray) -> None:
    """Second-order finite difference (central inside, one-sided at the ends), like np.gradient."""
    if len(values) < 2:
        out[:] = 0.0
        return
    out[1:-1] = (values[2:] - values[:-2]) / (2.0 * step_s)
    out[0] = (values[1] - values[0]) / step_s
    out[-1] = (values[-1] - values[-2]) / step_s
