"""A PID on n axes with anti-windup and derivative on measurement, explicit dt, no hidden clock."""

from __future__ import annotations

import math
from collections.abc import Sequence


class Pid:
    """out_i = kp_i e_i + ki_i I_i + kd_i e_rate_i per axis, clamped to +-output_limit_i.

    `error_rate` is passed in (reference rate minus the *measured* rate), never obtained by
    differencing the error, so a setpoint step gives no derivative kick. Anti-windup: the integral
    term ki*I is clamped to +-integral_limit, and the integral does not grow while the output is
    saturated in the direction of the error (conditional integration). Plain floats: this runs
    every control step on three axes, where numpy's per-call overhead would dominate.
    """

    def __init__(
        self,
        n_axes: int,
        integral_limit: float | Sequence[float],
        output_limit: float | Sequence[float] = math.inf,
    ) -> None:
        self.n_axes = n_axes
        self.integral_limit = _per_axis(integral_limit, n_axes)
        self.output_limit = _per_axis(output_limit, n_axes)
        self.integral = [0.0] * n_axes

    def reset(self) -> None:
        self.integral = [0.0] * self.n_axes

    def update(
        self,
        error: Sequence[float],
        error_rate: Sequence[float],
        dt_s: float,
        kp: float | Sequence[float],
        ki: float | Sequence[float],
        kd: float | Sequence[float],
    ) -> list[float]:
        """Outputs for one step of length dt_s [s] > 0 with the given (possibly adapted) gains.

        All axes in one call over floats (lists pass through as they are); the clamps are
        written as comparisons, each equal to min(max(value, -limit), limit).
        """
        if not dt_s > 0.0:
            raise ValueError(f"Pid.update: dt_s must be > 0, got {dt_s!r}")
        n = self.n_axes
        error, error_rate = _per_axis(error, n), _per_axis(error_rate, n)
        kp, ki, kd = _per_axis(kp, n), _per_axis(ki, n), _per_axis(kd, n)
        stored_integral, integral, out = self.integral, [], []
        for i in range(n):
            e, rate, i_gain, limit = error[i], error_rate[i], ki[i], self.output_limit[i]
            stored = stored_integral[i]
            candidate = stored + e * dt_s
            if i_gain > 0.0:
                bound = self.integral_limit[i] / i_gain
                candidate = (
                    -bound if candidate < -bound else (bound if candidate > bound else candidate)
                )
            unclamped = kp[i] * e + i_gain * candidate + kd[i] * rate
            saturated = unclamped > limit or unclamped < -limit
            if not (saturated and (unclamped > 0.0) == (e > 0.0) and e != 0.0):  # not winding up
                stored = candidate
            integral.append(stored)
            value = kp[i] * e + i_gain * stored + kd[i] * rate
            out.append(-limit if value < -limit else (limit if value > limit else value))
        self.integral = integral
        return out


def _per_axis(value: float | Sequence[float], n_axes: int) -> list[float]:
    """n_axes floats: a list of that length as it is, a number repeated, else converted."""
    if isinstance(value, list) and len(value) == n_axes:
        return value
    if isinstance(value, int | float):
        return [float(value)] * n_axes
    values = [float(v) for v in value]
    if len(values) != n_axes:
        raise ValueError(f"expected {n_axes} per-axis values, got {len(values)}")
    return values
