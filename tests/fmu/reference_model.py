"""Independent Python reference of the Quadrotor FMU (fmu/c/Quadrotor/readme.md), for tests only.

Written from the readme's equations, not from model.c, and with another attitude representation:
the FMU integrates a unit quaternion, this model the rotation matrix itself, Ṙ = R [ω]×, valid at
any attitude (no Euler singularity, no quaternion). The torques come from rotor positions and spin
directions (cross products), the body-rate dynamics from I·ω̇ = τ − ω × Iω with numpy. Inputs are
held constant over each communication step (zero-order hold, as the FMU does) and each step is
integrated by scipy's DOP853.

Frames: world x, y horizontal, z up; body FLU. State vector (22,): position [m], world velocity
[m/s], R body -> world row by row (9), body rates (p, q, r) [rad/s], then the four applied rotor
thrusts [N] (only evolving when tau_motor > 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadcosim.vehicle import VehicleParams

N_ROTORS = 4
N_INITIAL_STATES = 12  # x0..r0: position, velocity, ZYX Euler angles, body rates
N_RIGID_STATES = 18  # position, velocity, R (9), body rates
ROTATION = slice(6, 15)
RATES = slice(15, 18)
REFERENCE_RTOL = 1e-10
REFERENCE_ATOL = 1e-12
# Rotor positions per unit arm length, body FLU: 1 front (+x), 2 left (+y), 3 back, 4 right.
ROTOR_DIRECTIONS = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
# Reaction torque about body +z per unit k_m·thrust: +1 for clockwise rotors (1, 3) seen from above.
ROTOR_REACTION_SIGN = np.array([1.0, -1.0, 1.0, -1.0])
BODY_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class ReferenceRun:
    """A reference simulation sampled at the communication points t_k = k·step_s.

    time_s (N+1,); states (N+1, 22) as in the module docstring; thrust_torque (N+1, 4) the applied
    U1 [N], U2..U4 [N·m] as the FMU reports them at each communication point.
    """

    time_s: np.ndarray
    states: np.ndarray
    thrust_torque: np.ndarray

    @property
    def rotations(self) -> np.ndarray:
        """(N+1, 3, 3) R body -> world at each communication point."""
        return self.states[:, ROTATION].reshape(-1, 3, 3)

    def column(self, name: str) -> np.ndarray:
        """One output by its FMU name (x, y, z, vx, vy, vz, phi, theta, psi, p, q, r, U1..U4).

        phi, theta, psi are the ZYX angles of R (principal values), away from theta = ±pi/2."""
        translation = ("x", "y", "z", "vx", "vy", "vz")
        if name in translation:
            return self.states[:, translation.index(name)]
        if name in ("p", "q", "r"):
            return self.states[:, RATES][:, ("p", "q", "r").index(name)]
        if name in ("phi", "theta", "psi"):
            return np.array([zyx_angles(r) for r in self.rotations])[
                :, ("phi", "theta", "psi").index(name)
            ]
        if name in ("U1", "U2", "U3", "U4"):
            return self.thrust_torque[:, int(name[1]) - 1]
        raise KeyError(f"the reference run has no output {name!r}")


def rotation_body_to_world(phi: float, theta: float, psi: float) -> np.ndarray:
    """R = Rz(psi)·Ry(theta)·Rx(phi), (3, 3), maps body vectors to the world frame."""
    c, s = np.cos, np.sin
    rx = np.array([[1.0, 0.0, 0.0], [0.0, c(phi), -s(phi)], [0.0, s(phi), c(phi)]])
    ry = np.array([[c(theta), 0.0, s(theta)], [0.0, 1.0, 0.0], [-s(theta), 0.0, c(theta)]])
    rz = np.array([[c(psi), -s(psi), 0.0], [s(psi), c(psi), 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def zyx_angles(rotation: np.ndarray) -> tuple[float, float, float]:
    """(phi, theta, psi) with R = Rz(psi)·Ry(theta)·Rx(phi); phi, psi in (-pi, pi]."""
    phi = np.arctan2(rotation[2, 1], rotation[2, 2])
    theta = np.arctan2(-rotation[2, 0], np.hypot(rotation[0, 0], rotation[1, 0]))
    psi = np.arctan2(rotation[1, 0], rotation[0, 0])
    return float(phi), float(theta), float(psi)


def skew(vector: np.ndarray) -> np.ndarray:
    """[v]×, (3, 3): skew(v) @ u == cross(v, u)."""
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def clamp_commands(params: VehicleParams, commands_n: np.ndarray) -> np.ndarray:
    """Rotor commands [N] limited to [0, f_max]."""
    return np.clip(np.asarray(commands_n, float), 0.0, params.max_rotor_thrust_n)


def thrust_and_torque(params: VehicleParams, thrusts_n: np.ndarray) -> tuple[float, np.ndarray]:
    """Total thrust U1 [N] and body torque (3,) [N·m] of rotor thrusts (4,) from the geometry."""
    positions = params.arm_length_m * ROTOR_DIRECTIONS
    forces = np.outer(thrusts_n, BODY_Z)
    torque = np.cross(positions, forces).sum(axis=0)
    torque = torque + BODY_Z * params.torque_coeff_m * float(ROTOR_REACTION_SIGN @ thrusts_n)
    return float(np.sum(thrusts_n)), torque


def applied_thrusts(params: VehicleParams, state: np.ndarray, commands_n: np.ndarray) -> np.ndarray:
    """Rotor thrusts [N] acting on the body: the lag states, else the clamped commands."""
    if params.motor_time_constant_s > 0.0:
        return state[N_RIGID_STATES:]
    return clamp_commands(params, commands_n)


def derivative(
    params: VehicleParams, state: np.ndarray, commands_n: np.ndarray, external_force_n: np.ndarray
) -> np.ndarray:
    """Time derivative (22,) of the state for held rotor commands (4,) and world force (3,)."""
    velocity, rotation, omega = state[3:6], state[ROTATION].reshape(3, 3), state[RATES]
    u1, torque = thrust_and_torque(params, applied_thrusts(params, state, commands_n))
    gravity = np.array([0.0, 0.0, -params.gravity_m_s2])
    accel = (rotation @ (BODY_Z * u1) + external_force_n) / params.mass_kg + gravity
    rotation_dot = rotation @ skew(omega)
    inertia = np.array([params.ixx_kg_m2, params.iyy_kg_m2, params.izz_kg_m2])
    omega_dot = (torque - np.cross(omega, inertia * omega)) / inertia
    lag = np.zeros(N_ROTORS)
    if params.motor_time_constant_s > 0.0:
        target = clamp_commands(params, commands_n)
        lag = (target - state[N_RIGID_STATES:]) / params.motor_time_constant_s
    return np.concatenate([velocity, accel, rotation_dot.ravel(), omega_dot, lag])


def rigid_state(initial_state: np.ndarray) -> np.ndarray:
    """The (18,) rigid-body state of x0..r0 (12,): position, velocity, R(phi, theta, psi), rates."""
    initial_state = np.asarray(initial_state, float)
    rotation = rotation_body_to_world(*initial_state[6:9])
    return np.concatenate([initial_state[:6], rotation.ravel(), initial_state[9:12]])


def simulate(
    params: VehicleParams,
    initial_state: np.ndarray,
    commands_n: np.ndarray,
    external_force_n: np.ndarray,
    step_s: float,
    initial_commands_n: np.ndarray | None = None,
    rtol: float = REFERENCE_RTOL,
    atol: float = REFERENCE_ATOL,
) -> ReferenceRun:
    """Integrate N communication steps with inputs held over each.

    initial_state (12,) x0..r0 (the ZYX angles become R); commands_n (N, 4) rotor commands [N]
    and external_force_n (N, 3) world force [N] for step k (from t_k to t_k+1);
    initial_commands_n (4,) the commands set at initialisation (start the motor states and give
    U at t_0; default: the first step's).
    """
    from scipy.integrate import solve_ivp  # here: scipy.integrate costs collection ~0.15 s

    commands_n = np.asarray(commands_n, float)
    external_force_n = np.asarray(external_force_n, float)
    first = commands_n[0] if initial_commands_n is None else np.asarray(initial_commands_n, float)
    state = np.concatenate([rigid_state(initial_state), clamp_commands(params, first)])
    states, wrenches = [state], [_wrench_row(params, state, first)]
    for k, (command, force) in enumerate(zip(commands_n, external_force_n, strict=True)):
        solution = solve_ivp(
            lambda _t, s, c=command, f=force: derivative(params, s, c, f),
            (k * step_s, (k + 1) * step_s),
            state,
            method="DOP853",
            rtol=rtol,
            atol=atol,
        )
        if not solution.success:
            raise RuntimeError(f"solve_ivp failed in step {k}: {solution.message}")
        state = solution.y[:, -1]
        states.append(state)
        wrenches.append(_wrench_row(params, state, command))
    time_s = np.arange(len(states)) * step_s
    return ReferenceRun(time_s, np.array(states), np.array(wrenches))


def _wrench_row(params: VehicleParams, state: np.ndarray, commands_n: np.ndarray) -> np.ndarray:
    u1, torque = thrust_and_torque(params, applied_thrusts(params, state, commands_n))
    return np.concatenate([[u1], torque])


def sinusoidal_inputs(params: VehicleParams, time_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A time-varying, asymmetric test input at times (N,): rotor commands (N, 4) around hover,
    each rotor with its own frequency and phase, and a world external force (N, 3) [N]."""
    t = np.asarray(time_s, float)[:, None]
    hover = params.hover_thrust_n / N_ROTORS
    amplitude = np.array([0.012, 0.010, 0.008, 0.014])
    frequency_hz = np.array([0.9, 1.3, 0.7, 1.1])
    phase = np.array([0.0, 1.1, 2.3, 4.0])
    commands = hover * (1.0 + amplitude * np.sin(2.0 * np.pi * frequency_hz * t + phase))
    force_amplitude = np.array([0.3, -0.2, 0.15])
    force_frequency_hz = np.array([0.4, 0.6, 0.25])
    force_phase = np.array([0.3, 0.0, 1.0])
    force = force_amplitude * np.sin(2.0 * np.pi * force_frequency_hz * t + force_phase)
    return commands, force
