"""The C structures of the compiled step (c/compiled_step.c), field for field: the pid
controller's constants (PidParams) and state (PidState), the parallel controller's MPC channel
between solves (MpcChannelState), and one flight (Flight). A field
changed there is changed here."""

from __future__ import annotations

import ctypes

RECORD_COLUMNS = (
    "time_s",
    "position_m",
    "velocity_m_s",
    "euler_rad",
    "body_rates_rad_s",
    "reference_m",
    "reference_velocity_m_s",
    "thrust_torque",
    "rotor_thrusts_n",
    "wind_force_n",
    "alpha",
    "mpc_triggered",
    "mpc_solve_ms",
    "controller_ms",
    "response_ms",
    "gains",
)
"""The record's fields in compiled_step.c's COL_* order (FlightRecord's; a test checks)."""
STOP_DONE, STOP_DIVERGED, STOP_FMI, STOP_PYTHON, STOP_TERMINATED, STOP_SOLVE = range(6)
"""Why a chunk stopped (compiled_step.c): flown to its end; the position error passed the
bound; a step function refused; Python flies the next step (it raises there); the FMU asked
to terminate; the parallel controller's trigger fired (Python solves, the chunk goes on)."""

D3 = ctypes.c_double * 3
PTR = ctypes.c_void_p
I64 = ctypes.c_int64


class PidParams(ctypes.Structure):
    """compiled_step.c's PidParams: the pid controller's and the mixer's constants."""

    _fields_ = [
        *((name, ctypes.c_double) for name in (
            "mass_kg", "gravity_m_s2", "max_tilt_rad", "control_period_s",
            "min_thrust_fraction", "arm_length_m", "torque_coeff_m", "max_rotor_thrust_n",
        )),
        *((name, D3) for name in (
            "inertia", "attitude_kp", "attitude_kd", "integral_limit", "output_limit",
        )),
        *((name, I64) for name in (
            "acceleration_feedforward", "attitude_feedforward", "fuzzy", "fusion_weight",
        )),
        *((name, PTR) for name in ("nodes", "inv_width", "values", "bucket_cell")),
        *((name, I64) for name in ("n_nodes", "buckets_per_unit", "cells_per_interval")),
        ("inv_error_scale", ctypes.c_double),
        ("inv_rate_scale", ctypes.c_double),
    ]  # fmt: skip


class PidState(ctypes.Structure):
    """compiled_step.c's PidState: what the controller carries from step to step."""

    _fields_ = [
        *((name, D3) for name in (
            "integral", "k0", "kp", "ki", "kd", "last_error", "last_error_rate",
        )),
        ("error_norm_m", ctypes.c_double),
        ("alpha", ctypes.c_double),
        ("last_s", ctypes.c_double),
    ]  # fmt: skip


KIND_PARALLEL, KIND_MPC, KIND_CASCADE = range(3)
"""compiled_step.c's KIND_*: whose MPC channel an MpcChannelState is."""


class MpcChannelState(ctypes.Structure):
    """compiled_step.c's MpcChannelState: the MPC channel of the parallel (between solves), the
    mpc or the cascade controller (`kind`)."""

    _fields_ = [
        ("kind", I64),
        ("plan_inputs", PTR),
        *((name, I64) for name in (
            "plan_rows", "has_plan", "age_steps", "control_horizon", "steps", "last_row",
            "defer_solves",
        )),
        *((name, ctypes.c_double) for name in ("error_at_solve_m", "delta_m", "sigma")),
        ("pending_u_pid", ctypes.c_double * 4),
        ("pending_alpha", ctypes.c_double),
        ("pending_error_m", ctypes.c_double),
        ("pending_begin_ns", I64),
    ]  # fmt: skip


class Flight(ctypes.Structure):
    """compiled_step.c's Flight: the plant's instance and step functions, the reference and
    wind tables, the record's arrays, and how far the last chunk got."""

    _fields_ = [
        ("component", PTR),
        *((name, PTR) for name in ("set_real", "do_step", "get_real")),
        ("fmi3", I64),
        ("input_refs", PTR),
        ("output_refs", PTR),
        ("n_inputs", I64),
        ("n_outputs", I64),
        ("inputs", PTR),
        ("outputs", PTR),
        ("state_index", I64 * 4),
        ("start_time_s", ctypes.c_double),
        ("step_s", ctypes.c_double),
        ("plant_steps", I64),
        *((name, PTR) for name in (
            "ref_position", "ref_velocity", "ref_acceleration", "ref_yaw", "ref_yaw_rate",
        )),
        ("preview_rows", I64),
        ("wind", PTR),
        ("bound_sq_m2", ctypes.c_double),
        ("response_ms", ctypes.c_double),
        ("table", PTR),
        ("width", I64),
        ("offset", I64 * len(RECORD_COLUMNS)),
        ("triggered", PTR),
        *((name, I64) for name in ("completed_steps", "stop", "failed_function", "fmi_status")),
    ]  # fmt: skip
