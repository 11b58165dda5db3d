"""The C structure of the compiled step on a flight computer (c/timed_step.h's Timed), field for
field, and its constants: the task kinds, the job table's columns. A field changed there is
changed here."""

from __future__ import annotations

import ctypes

TASK_POSITION, TASK_MPC, TASK_ATTITUDE = range(3)
"""timed_step.h's TASK_*: what a task of the table does."""
MAX_TASKS = 3
STATE_VALUES = 12
COMMAND_VALUES = 12
SETPOINT_VALUES = 10
POSITION_VALUES = SETPOINT_VALUES + 3
JOB_COLUMNS = ("task", "release", "deadline", "start", "finish", "preemptions", "cost")
"""A row of the job table (timed_step.h J_*; times [ns], -1: not reached)."""
SEGMENT_FIELDS, SKIP_FIELDS = 4, 2
WAITING_FIELDS = 1 + STATE_VALUES
"""A waiting job's row of Timed.waiting: its control step, its sampled state."""

I64 = ctypes.c_int64
F64 = ctypes.c_double
PTR = ctypes.c_void_p


class Timed(ctypes.Structure):
    """timed_step.h's Timed: the task table and its costs, the core, the tallies' arrays, what
    the tasks published, the commands waiting for their grid point, the period, a solve."""

    _fields_ = [
        ("n_tasks", I64),
        ("kind", I64 * MAX_TASKS),
        ("period_ns", I64 * MAX_TASKS),
        ("sporadic", I64 * MAX_TASKS),
        ("asynchronous", I64), ("mpc_task", I64), ("request", I64),
        ("cost_ns", (I64 * 2) * MAX_TASKS),
        ("nothing_ns", I64),
        *((name, I64) for name in (
            "control_period_ns", "grid_ns", "grid_steps", "held_steps", "cap", "late",
        )),
        ("queue_next", PTR), ("tail", I64 * MAX_TASKS), ("waiting", PTR),
        ("equilibrium_u", F64 * 4),
        ("now_ns", I64),
        ("last", I64),
        ("open", I64 * MAX_TASKS),
        ("remaining_ns", I64 * MAX_TASKS),
        ("sample_step", I64 * MAX_TASKS),
        ("last_cost_ns", I64 * MAX_TASKS),
        ("sample", (F64 * STATE_VALUES) * MAX_TASKS),
        ("jobs", PTR), ("n_jobs", I64), ("jobs_capacity", I64),
        ("segments", PTR), ("n_segments", I64), ("segments_capacity", I64),
        ("skips", PTR), ("n_skips", I64), ("solves", PTR), ("n_solves", I64),
        ("responses", PTR), ("n_responses", I64), ("start_costs", PTR), ("started", I64),
        ("full", I64),
        ("position_pending", F64 * POSITION_VALUES),
        ("position_out", F64 * POSITION_VALUES),
        ("mpc_pending", F64 * 4),
        ("mpc_out", F64 * 4),
        ("mpc_pending_solve_ms", F64),
        ("attitude_pending", F64 * COMMAND_VALUES),
        *((name, I64) for name in (
            "has_position", "has_mpc", "mpc_pending_solved", "attitude_writes",
        )),
        ("w_head", I64), ("w_queued", I64), ("w_capacity", I64),
        ("w_grid", PTR), ("w_response", PTR), ("slice_at", PTR),
        ("w_command", PTR), ("slice_thrusts", PTR),
        ("effect", F64 * COMMAND_VALUES),
        ("effect_response", I64),
        *((name, I64) for name in ("released_step", "solved", "desktop_ns", "period_begin_ns")),
        *((name, I64) for name in ("slice_steps", "offset", "slice_released")),
        ("solve_ms", F64),
        ("period_state", F64 * STATE_VALUES),
        *((name, I64) for name in (
            "solve_task", "solve_ready", "solve_cost_ns", "solve_budget_ns",
        )),
        ("solve_given_ms", F64),
        ("solve_u", F64 * 4),
        ("solve_command", F64 * COMMAND_VALUES),
        ("solve_plan", PTR),
        ("solve_plan_rows", I64), ("solve_plan_id", I64),
        ("plan_pending", PTR), ("plan_out", PTR),
        *((name, I64) for name in (
            "plan_pending_rows", "plan_out_rows", "plan_pending_step", "plan_out_step",
            "plan_pending_id", "plan_out_id", "has_plan_out", "applied_row", "applied_id",
        )),
        ("solve_error_m", F64), ("plan_pending_error_m", F64),
        ("adopted", I64),
    ]  # fmt: skip
