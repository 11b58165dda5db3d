"""The record of one flight: per-step arrays with units, easy to turn into CSV or metrics."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

NOT_STARTED, RUNNING = "not started", "running"
COMPLETED, ABORTED, DIVERGED, INTERRUPTED = "completed", "aborted", "diverged", "interrupted"
FLIGHT_STATUSES = (COMPLETED, ABORTED, DIVERGED, INTERRUPTED)
"""How a flight ends: all its steps flown; stopped by a failure of the link, the plant or the
controller; stopped because the vehicle diverged (non-finite state, or a position error past
the scenario's divergence_error_m); stopped by the user (SIGINT, SIGTERM)."""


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
    status: str = NOT_STARTED
    """One of FLIGHT_STATUSES once flown (the arrays hold the completed steps)."""
    message: str = ""
    """One line: how the flight ended, with the step and the value where it ended early."""
    wall_s: float = 0.0

    def __post_init__(self) -> None:
        # The float arrays are views of one (steps, FLOAT_COLUMNS) table, so a step is recorded
        # with one row assignment (record_step); mpc_triggered is its own bool array.
        self._table = np.full((self.steps, FLOAT_COLUMNS), np.nan)
        for name, (start, columns) in FLOAT_SLICES.items():
            setattr(self, name, self._table[:, start] if columns == 1 else
                    self._table[:, start : start + columns])  # fmt: skip
        self.mpc_triggered = np.zeros(self.steps, dtype=bool)

    def record_step(self, step: int, values: list[float], mpc_triggered: bool) -> None:
        """Step `step`'s values, in FLOAT_SLICES order (every float array's columns), at once."""
        self._table[step] = values
        self.mpc_triggered[step] = mpc_triggered

    def truncated(self) -> FlightRecord:
        """A copy holding only the completed steps."""
        n = self.completed_steps
        out = FlightRecord(n)
        for name in ARRAY_LAYOUT:
            setattr(out, name, getattr(self, name)[:n].copy())
        out.completed_steps, out.wall_s = n, self.wall_s
        out.status, out.message = self.status, self.message
        return out

    def every(self, stride: int) -> FlightRecord:
        """A copy holding every `stride`-th completed step (for drawing long flights)."""
        rows = slice(0, self.completed_steps, stride)
        out = FlightRecord(len(range(*rows.indices(self.completed_steps))))
        for name in ARRAY_LAYOUT:
            setattr(out, name, getattr(self, name)[rows].copy())
        out.completed_steps, out.wall_s = out.steps, self.wall_s
        out.status, out.message = self.status, self.message
        return out

    @staticmethod
    def array_names() -> tuple[str, ...]:
        return tuple(ARRAY_LAYOUT)


ARRAY_LAYOUT: dict[str, tuple[int, object]] = {
    "time_s": (1, np.nan),
    "position_m": (3, np.nan),
    "velocity_m_s": (3, np.nan),
    "euler_rad": (3, np.nan),
    "body_rates_rad_s": (3, np.nan),
    "reference_m": (3, np.nan),
    "reference_velocity_m_s": (3, np.nan),
    "wind_force_n": (3, np.nan),
    "thrust_torque": (4, np.nan),
    "rotor_thrusts_n": (4, np.nan),
    "alpha": (1, np.nan),
    "mpc_triggered": (1, False),
    "mpc_solve_ms": (1, np.nan),
    "controller_ms": (1, np.nan),
    "gains": (3, np.nan),
}
"""Per-step arrays of a FlightRecord: columns per step and initial fill (False: a bool array)."""
FLOAT_SLICES: dict[str, tuple[int, int]] = {}
"""Float array -> (first column, columns) in a record's table, in ARRAY_LAYOUT order."""
for _name, (_columns, _fill) in ARRAY_LAYOUT.items():
    if _fill is not False:
        FLOAT_SLICES[_name] = (sum(c for _, c in FLOAT_SLICES.values()), _columns)
FLOAT_COLUMNS = sum(columns for _, columns in FLOAT_SLICES.values())
BYTES_PER_VALUE = 8
RECORD_COPIES = 3
"""Peak copies of a record: the record, its truncated copy when a flight ends early, the table
trajectory.csv is written from."""


def record_bytes(steps: int) -> int:
    """Memory [bytes] the record of a flight of `steps` steps takes at its peak."""
    values_per_step = sum(columns for columns, _ in ARRAY_LAYOUT.values())
    return steps * values_per_step * BYTES_PER_VALUE * RECORD_COPIES
