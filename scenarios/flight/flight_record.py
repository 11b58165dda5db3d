"""The record of one flight: per-step arrays with units, easy to turn into CSV or metrics."""

from __future__ import annotations

from dataclasses import dataclass

from quadcosim.scenarios.flight.record_fields import PerStepRecord, RecordField

NOT_STARTED, RUNNING = "not started", "running"
COMPLETED, ABORTED, DIVERGED, INTERRUPTED = "completed", "aborted", "diverged", "interrupted"
FLIGHT_STATUSES = (COMPLETED, ABORTED, DIVERGED, INTERRUPTED)
"""How a flight ends: all its steps flown; stopped by a failure of the link, the plant or the
controller; stopped because the vehicle diverged (non-finite state, or a position error past
the scenario's divergence_error_m); stopped by the user (SIGINT, SIGTERM)."""
FAILED = "failed"
"""A run whose flight never gave a result: it raised before or instead of flying (a plant FMU
that would not load or instantiate; a bug). result.json says so (experiments/run.py); a
campaign's row of a flight that raised says the same (campaign/rows.py)."""


@dataclass
class FlightRecord(PerStepRecord):
    """Per control step k (time t_k = k Ts): the measured state at t_k, the reference at t_k and
    the command applied over [t_k, t_k+1). World frame z up, ZYX Euler angles, body FLU rates.

    The per-step fields below are the record's schema, written only here (record_fields.py):
    each is an array of shape (N,) for one column, (N, columns) for more; the class derives
    FIELDS, its arrays and record_step(step, *, <one keyword per field>), and outputs.py
    trajectory.csv's header from them. A new column is one more field here.
    """

    time_s = RecordField(("time_s",), "s", "t_k")
    position_m = RecordField(("x_m", "y_m", "z_m"), "m", "position")
    velocity_m_s = RecordField(("vx_m_s", "vy_m_s", "vz_m_s"), "m/s", "velocity, world frame")
    euler_rad = RecordField(("phi_rad", "theta_rad", "psi_rad"), "rad", "roll, pitch, yaw")
    body_rates_rad_s = RecordField(("p_rad_s", "q_rad_s", "r_rad_s"), "rad/s", "body rates")
    reference_m = RecordField(("x_ref_m", "y_ref_m", "z_ref_m"), "m", "reference position")
    reference_velocity_m_s = RecordField(
        ("vx_ref_m_s", "vy_ref_m_s", "vz_ref_m_s"), "m/s", "reference velocity"
    )
    thrust_torque = RecordField(
        ("U1_n", "U2_n_m", "U3_n_m", "U4_n_m"),
        "N, N·m",
        "the controller's total thrust U1 along body z and torques U2..U4 about body x, y, z",
    )
    rotor_thrusts_n = RecordField(
        ("f1_n", "f2_n", "f3_n", "f4_n"),
        "N",
        "rotor thrusts after the mixer, as applied to the plant",
    )
    wind_force_n = RecordField(
        ("wind_x_n", "wind_y_n", "wind_z_n"), "N", "external force on the vehicle, world frame"
    )
    alpha = RecordField(
        ("alpha",), "1", "fusion weight α of the parallel controller (`nan` for the others)"
    )
    mpc_triggered = RecordField(
        ("mpc_triggered",), "0 or 1", "1 if the MPC solved its QP on this step, else 0", bool
    )
    mpc_solve_ms = RecordField(
        ("mpc_solve_ms",), "ms", "that solve's time (0 when it did not solve)"
    )
    controller_ms = RecordField(
        ("controller_ms",),
        "ms",
        "the controller's whole compute time for the step (update + mixer)",
    )
    response_ms = RecordField(
        ("response_ms",),
        "ms",
        "the applied command's response time, from its state's sample to its taking effect "
        "(0: at t_k; on a flight computer the command in effect at t_k+1, `nan` before the "
        "first; `nan` where the transport does not know it)",
    )
    gains = RecordField(
        ("kp_1_s2", "ki_1_s3", "kd_1_s"),
        "1/s², 1/s³, 1/s",
        "position-loop gains Kp, Ki, Kd in use, mean over the axes (`nan` where no PID)",
    )

    steps: int
    completed_steps: int = 0
    status: str = NOT_STARTED
    """One of FLIGHT_STATUSES once flown (the arrays hold the completed steps)."""
    message: str = ""
    """One line: how the flight ended, with the step and the value where it ended early."""
    wall_s: float = 0.0

    def __post_init__(self) -> None:
        self._allocate_arrays(self.steps)

    def truncated(self) -> FlightRecord:
        """A copy holding only the completed steps."""
        return self._copy(slice(0, self.completed_steps))

    def every(self, stride: int) -> FlightRecord:
        """A copy holding every `stride`-th completed step (for drawing long flights)."""
        return self._copy(slice(0, self.completed_steps, stride))

    def _copy(self, rows: slice) -> FlightRecord:
        out = type(self)(len(range(*rows.indices(self.completed_steps))))
        self._copy_rows_into(out, rows)
        out.completed_steps, out.wall_s = out.steps, self.wall_s
        out.status, out.message = self.status, self.message
        return out

    @classmethod
    def array_names(cls) -> tuple[str, ...]:
        return tuple(item.name for item in cls.FIELDS)


RECORD_FIELDS = FlightRecord.FIELDS
"""The per-step fields of a flight record, in trajectory.csv's column order."""
BYTES_PER_VALUE = 8
RECORD_COPIES = 3
"""Peak copies of a record: the record, its truncated copy when a flight ends early, the table
trajectory.csv is written from."""


def record_bytes(steps: int) -> int:
    """Memory [bytes] the record of a flight of `steps` steps takes at its peak."""
    values_per_step = sum(item.width for item in RECORD_FIELDS)
    return steps * values_per_step * BYTES_PER_VALUE * RECORD_COPIES
