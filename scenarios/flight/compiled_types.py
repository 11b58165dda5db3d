"""The C structure of the compiled step (c/compiled_step.h), field for field: one flight
(Flight), its record's columns and why a chunk stopped. A field changed there is changed here;
the controllers' structures are controller/compiled_structs.py's."""

from __future__ import annotations

import ctypes

from quadcosim.controller.compiled_structs import I64, PTR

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
