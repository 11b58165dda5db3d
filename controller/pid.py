"""A vector PID with anti-windup and derivative on measurement, explicit dt, no hidden clock."""

from __future__ import annotations

import numpy as np


class Pid:
    """PID on n axes: out = kp*e + ki*I + kd*e_rate, clamped to +-output_limit.

    `error_rate` is passed in (reference rate minus the *measured* rate), never obtained by
    differencing the error, so a setpoint step gives no derivative kick. Anti-windup: the integral
    term ki*I is clamped to +-integral_limit, and the integral does not grow while the output is
    saturated in the direction of the error (conditional integration).
    """

    def __init__(self, n_axes: int, integral_limit: float | np.ndarray,
                 output_limit: float | np.ndarray = np.inf) -> None:
        self.integral_limit = np.broadcast_to(np.asarray(integral_limit, float), (n_axes,)).copy()
        self.output_limit = np.broadcast_to(np.asarray(output_limit, float), (n_axes,)).copy()
        self.integral = np.zeros(n_axes)

    def reset(self) -> None:
        self.integral[:] = 0.0

    def update(self, error: np.ndarray, error_rate: np.ndarray, dt_s: float,
               kp: np.ndarray | float, ki: np.ndarray | float, kd: np.ndarray | float) -> np.ndarray:
        """Output for one step of length dt_s [s] > 0 with the given (possibly adapted) gains."""
        if not dt_s > 0.0:
            raise ValueError(f"Pid.update: dt_s must be > 0, got {dt_s!r}")
        candidate = self.integral + error * dt_s
        ki_arr = np.broadcast_to(np.asarray(ki, float), candidate.shape)
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = np.where(ki_arr > 0.0, self.integral_limit / ki_arr, np.inf)
        candidate = np.clip(candidate, -bound, bound)
        unclamped = kp * error + ki_arr * candidate + kd * error_rate
        saturated = np.abs(unclamped) > self.output_limit
        winding = saturated & (np.sign(unclamped) == np.sign(error))
        self.integral = np.where(winding, self.integral, candidate)
        output = kp * error + ki_arr * self.integral + kd * error_rate
        return np.clip(output, -self.output_limit, self.output_limit)
