"""The C structures of the compiled controllers (controller/c/compiled_controllers.h), field for
field: the pid controller's constants (PidParams) and state (PidState), the parallel, mpc or
cascade controller's MPC channel (MpcChannelState), and a step's reference preview (Reference).
A field changed there is changed here."""

from __future__ import annotations

import ctypes

D3 = ctypes.c_double * 3
PTR = ctypes.c_void_p
I64 = ctypes.c_int64


class PidParams(ctypes.Structure):
    """compiled_controllers.h's PidParams: the pid controller's and the mixer's constants."""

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
    """compiled_controllers.h's PidState: what the controller carries from step to step."""

    _fields_ = [
        *((name, D3) for name in (
            "integral", "k0", "kp", "ki", "kd", "last_error", "last_error_rate",
        )),
        ("error_norm_m", ctypes.c_double),
        ("alpha", ctypes.c_double),
        ("last_s", ctypes.c_double),
    ]  # fmt: skip


KIND_PARALLEL, KIND_MPC, KIND_CASCADE = range(3)
"""compiled_controllers.h's KIND_*: whose MPC channel an MpcChannelState is."""


class MpcChannelState(ctypes.Structure):
    """compiled_controllers.h's MpcChannelState: the MPC channel of the parallel (between
    solves), the mpc or the cascade controller (`kind`)."""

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


class Reference(ctypes.Structure):
    """compiled_controllers.h's Reference: a step's reference preview, row 0 the step's (rows of
    3 for position, velocity, acceleration; of 1 for yaw, yaw rate), preview_rows rows."""

    _fields_ = [
        *((name, PTR) for name in (
            "ref_position", "ref_velocity", "ref_acceleration", "ref_yaw", "ref_yaw_rate",
        )),
        ("preview_rows", I64),
    ]  # fmt: skip
