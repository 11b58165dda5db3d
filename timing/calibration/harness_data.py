"""The headers the C harnesses include: qp_points.h (qp_harness.c) and kernel_points.h
(kernels.c, kernel_harness.c), from arrays the caller took from the controllers and a flight."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from quadcosim.timing.calibration.c_data import float_array, header, int_array

FACTORISATION_RHOS = (0.05, 0.5, 5.0)
"""The step sizes rho the QP harness refactorises for after its solves (each a region)."""
QP_INPUTS = 4
"""Inputs per step of the decision vector (the harness prints the first step's)."""


def qp_points_header(
    gradient_map: np.ndarray, gradient_constant: np.ndarray, parameters: np.ndarray
) -> str:
    """qp_points.h: the linear cost's map G (n, p), constant c (n,) and one parameter vector
    per step (K, p), for q = G p + c on the target."""
    ints, body = _linear_cost_data(gradient_map, gradient_constant, parameters)
    return header("QP_POINTS_H", {}, ints, body)


def _linear_cost_data(
    gradient_map: np.ndarray, gradient_constant: np.ndarray, parameters: np.ndarray
) -> tuple[dict[str, int], str]:
    """qp_points.h's integers and arrays (the QP harnesses' shared data)."""
    n, p = gradient_map.shape
    if parameters.ndim != 2 or parameters.shape[1] != p or gradient_constant.shape != (n,):
        raise ValueError(
            f"qp_points_header: G {gradient_map.shape}, c {gradient_constant.shape} and "
            f"parameters {parameters.shape} do not fit together"
        )
    body = (
        float_array("qp_gradient_map", gradient_map)
        + float_array("qp_gradient_constant", gradient_constant)
        + float_array("qp_parameters", parameters)
        + float_array("qp_factorisation_rho", FACTORISATION_RHOS)
    )
    ints = {
        "QP_VARIABLES": n,
        "QP_PARAMETERS": p,
        "QP_STEPS": len(parameters),
        "QP_INPUTS": QP_INPUTS,
        "QP_FACTORISATIONS": len(FACTORISATION_RHOS),
    }
    return ints, body


def kernel_points_header(
    scalars: Mapping[str, float],
    integers: Mapping[str, int],
    arrays: Mapping[str, np.ndarray],
    int_arrays: Mapping[str, np.ndarray],
) -> str:
    """kernel_points.h: the vehicle's and controllers' constants (scalars, integers), the
    fuzzy table and the recorded inputs (float and int arrays), each under its C name."""
    body = "".join(float_array(name, values) for name, values in arrays.items())
    body += "".join(int_array(name, values) for name, values in int_arrays.items())
    return header("KERNEL_POINTS_H", scalars, integers, body)


def daqp_points_header(
    qp: Mapping[str, np.ndarray],
    gradient_map: np.ndarray,
    gradient_constant: np.ndarray,
    parameters: np.ndarray,
) -> str:
    """daqp_points.h (daqp_harness.c): the dense QP of DAQP's setup, qp's `hessian` (n, n),
    `constraint` (m, n), `lower` and `upper` (m,), then qp_points.h's linear cost map and
    parameters (q = G p + c per step)."""
    hessian, constraint = qp["hessian"], qp["constraint"]
    n, m = hessian.shape[0], constraint.shape[0]
    if hessian.shape != (n, n) or constraint.shape != (m, n) or gradient_map.shape[0] != n:
        raise ValueError(
            f"daqp_points_header: H {hessian.shape}, C {constraint.shape} and G "
            f"{gradient_map.shape} do not fit together"
        )
    body = (
        float_array("dq_hessian", hessian)
        + float_array("dq_constraint", constraint)
        + float_array("dq_lower", qp["lower"])
        + float_array("dq_upper", qp["upper"])
    )
    ints, linear_cost = _linear_cost_data(gradient_map, gradient_constant, parameters)
    ints |= {"DQ_VARIABLES": n, "DQ_CONSTRAINTS": m}
    return header("DAQP_POINTS_H", {}, ints, body + linear_cost)
