"""Controller settings in one typed place: gains, MPC weights and horizons, event trigger.

Every number here that the paper gives carries its value; the others are our choices, each
explained in docs/controllers.md. All the controllers read the same objects, so where they
overlap (position PID, attitude loop, MPC, the offset-free MPC's observer) they share the
parameters.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from quadcosim.timing.work import OSQP, QP_SOLVERS
from quadcosim.vehicle import VehicleParams


@dataclass(frozen=True)
class PositionPidGains:
    """Position loop (per world axis): desired acceleration from position error. Paper's K0."""

    kp_1_s2: float = 4.500
    ki_1_s3: float = 0.800
    kd_1_s: float = 2.100
    integral_limit_m_s2: float = 4.0
    """Anti-windup: |Ki * integral| is clamped to this acceleration."""
    max_tilt_rad: float = 0.6
    """Desired roll/pitch are limited to this tilt (~34 deg)."""
    max_vertical_accel_m_s2: float = 8.0
    """|desired vertical acceleration| limit."""
    acceleration_feedforward: bool = True
    """Add the reference acceleration to the PID's desired acceleration (as PX4's position loop)."""
    attitude_feedforward: bool = True
    """Feed the roll/pitch rate and acceleration the reference needs (from its jerk and snap)
    forward through the attitude loop, so the attitude lag does not become tracking error."""


@dataclass(frozen=True)
class AttitudeGains:
    """Inner attitude loop (PD on angle, per body axis), as natural frequency and damping."""

    natural_frequency_rad_s: tuple[float, float, float] = (25.0, 25.0, 10.0)
    damping_ratio: tuple[float, float, float] = (0.9, 0.9, 0.9)


@dataclass(frozen=True)
class MpcSettings:
    """Linear MPC about hover (docs/controllers.md, "B: MPC") plus the weights the paper leaves
    open."""

    horizon_steps: int = 20  # Np
    control_horizon_steps: int = 10  # Nc
    q_position: tuple[float, float, float] = (10.0, 10.0, 15.0)  # paper: x, y, z
    q_angle: tuple[float, float, float] = (1.0, 1.0, 2.0)  # paper: phi, theta, psi
    q_velocity: tuple[float, float, float] = (1.0, 1.0, 1.0)  # ours
    q_angle_rate: tuple[float, float, float] = (0.05, 0.05, 0.05)  # ours
    r_increment: tuple[float, float, float, float] = (0.1, 0.1, 0.1, 0.1)  # paper, on delta U
    terminal_cost: bool = True
    """Terminal weight P from the discrete Riccati equation of (A, B, Q, R_terminal)."""
    r_terminal: tuple[float, float, float, float] = (0.1, 10.0, 10.0, 10.0)
    """Input weight (U1..U4) of the Riccati problem that defines P (ours)."""
    r_terminal_angle: float = 1.0
    """Cascade outer loop: Riccati input weight on the commanded roll/pitch [1/rad^2] (ours)."""
    eps_abs: float = 1e-5
    """OSQP tolerances: flights match exact solves (eps 1e-9) to 1e-5 m in composite RMSE."""
    eps_rel: float = 1e-5
    max_iter: int = 4000
    check_termination: int = 10
    """OSQP checks convergence every this many iterations (default 25; 10 measured faster)."""
    solver: str = OSQP
    """The QP solver (timing.work.QP_SOLVERS): "osqp" (ADMM, sparse) or "daqp" (dual active
    set on the dense QP, warm-started from the last working set; max_iter is its iteration
    limit). docs/controllers.md, "On a flight computer"."""

    def __post_init__(self) -> None:
        if self.solver not in QP_SOLVERS:
            raise ValueError(
                f"MpcSettings.solver must be one of {', '.join(QP_SOLVERS)}, got {self.solver!r}"
            )
        if not 1 <= self.control_horizon_steps <= self.horizon_steps:
            raise ValueError(
                "MpcSettings: need 1 <= control_horizon_steps <= horizon_steps, got "
                f"Nc={self.control_horizon_steps}, Np={self.horizon_steps}"
            )


@dataclass(frozen=True)
class OffsetFreeSettings:
    """The offset-free MPC's disturbance model and observer (controllers mpc-of, cascade-of,
    parallel-of; docs/controllers.md, "Offset-free MPC"). All of it is ours."""

    observer_time_constant_s: float = 0.05
    """Time constant of the disturbance estimate [s]: each estimate error decays by
    exp(-Ts / tau) per step (the observer's eigenvalues)."""

    def __post_init__(self) -> None:
        if not self.observer_time_constant_s > 0.0:
            raise ValueError(
                "OffsetFreeSettings.observer_time_constant_s must be > 0, got "
                f"{self.observer_time_constant_s!r}"
            )


@dataclass(frozen=True)
class EventTriggerSettings:
    """When the parallel controller re-solves its MPC (rule in docs/controllers.md)."""

    delta_m: float = 0.050
    sigma: float = 0.150


@dataclass(frozen=True)
class ControllerConfig:
    """Everything a controller is built from. `vehicle` is the controller's nominal model."""

    control_period_s: float = 0.010
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    position_pid: PositionPidGains = field(default_factory=PositionPidGains)
    attitude: AttitudeGains = field(default_factory=AttitudeGains)
    mpc: MpcSettings = field(default_factory=MpcSettings)
    trigger: EventTriggerSettings = field(default_factory=EventTriggerSettings)
    offset_free: OffsetFreeSettings = field(default_factory=OffsetFreeSettings)
    fuzzy_adaptive: bool = True
    """Adapt the position-loop gains with the fuzzy module (controllers A and D)."""

    def __post_init__(self) -> None:
        if not self.control_period_s > 0.0:
            raise ValueError(
                f"ControllerConfig.control_period_s must be > 0, got {self.control_period_s!r}"
            )

    @property
    def preview_steps(self) -> int:
        """Reference rows every controller receives: the current step plus the MPC horizon."""
        return self.mpc.horizon_steps + 1
