"""The record of one flight: per-step arrays with units, easy to turn into CSV or metrics."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class FlightRecord:
    """Per control step k (time t_k = k Ts): the measured state at t_k, the reference at t_k and
    the command applied over [t_k, t_k+1). World frame z up, ZYX Euler angles, body FLU rates.

    Shapes: time_s (N,), position_m / velocity_m_s / euler_rad / body_rates_rad_s / reference_m /
    reference_velocity_m_s / wind_force_n (N, 3), thrust_torque (N, 4) U1 [N], U2..U4 [N m],
    rotor_thrusts_n (N, 4), alpha / mpc_solve_ms / controller_ms (N,), mpc_triggered (N,) bool,
    gains (N, 3) mean Kp, Ki, Kd.
    """

    steps: int
    time_s: np.ndarray = field(init=False)
    position_m: np.ndarray = field(init=False)
    velocity_m_s: np.ndarray = field(init=False)
    euler_rad: np.ndarray = field(init=False)
    body_rates_rad_s: np.ndarray = field(init=False)
    reference_m: np.ndarray = field(init=False)
    reference_velocity_m_s: np.ndarray = field(init=False)
    wind_force_n: np.ndarray = field(init=False)
    thrust_torque: np.ndarray = field(init=False)
    rotor_thrusts_n: np.ndarray = field(init=False)
    alpha: np.ndarray = field(init=False)
    mpc_triggered: np.ndarray = field(init=False)
    mpc_solve_ms: np.ndarray = field(init=False)
    controller_ms: np.ndarray = field(init=False)
    gains: np.ndarray = field(init=False)
    completed_steps: int = 0
    status: str = "not started"
    """'completed', or why the flight ended early (the arrays hold the completed steps)."""
    wall_s: float = 0.0

    def __post_init__(self) -> None:
        n = self.steps
        for name in ("time_s", "alpha", "mpc_solve_ms", "controller_ms"):
            setattr(self, name, np.full(n, np.nan))
        for name in (
            "position_m",
            "velocity_m_s",
            "euler_rad",
            "body_rates_rad_s",
            "reference_m",
            "reference_velocity_m_s",
            "wind_force_n",
            "gains",
        ):
            setattr(self, name, np.full((n, 3), np.nan))
        self.thrust_torque = np.full((n, 4), np.nan)
        self.rotor_thrusts_n = np.full((n, 4), np.nan)
        self.mpc_triggered = np.zeros(n, dtype=bool)

    def truncated(self) -> FlightRecord:
        """A copy holding only the completed steps."""
        n = self.completed_steps
        out = FlightRecord(n)
        for name in self.array_names():
            setattr(out, name, getattr(self, name)[:n].copy())
        out.completed_steps, out.status, out.wall_s = n, self.status, self.wall_s
        return out

    @staticmethod
    def array_names() -> tuple[str, ...]:
        return (
            "time_s",
            "position_m",
            "velocity_m_s",
            "euler_rad",
            "body_rates_rad_s",
            "reference_m",
            "reference_velocity_m_s",
            "wind_force_n",
            "thrust_torque",
            "rotor_thrusts_n",
            "alpha",
            "mpc_triggered",
            "mpc_solve_ms",
            "controller_ms",
            "gains",
        )
