"""The fixed-cost pieces for the timing calibration: the constants and inputs their C twins
(timing/calibration/c/kernels.c) run on, and the check that the twins compute what the Python
computes on the same inputs (the PID channel's U1..U4, the rotor thrusts, the observer's
model disturbance and alpha)."""

from __future__ import annotations

import math
import struct

import numpy as np

from quadcosim.controller import attitude, disturbance_observer
from quadcosim.controller.attitude import AttitudeLoop
from quadcosim.controller.disturbance_observer import (
    DisturbanceObserver,
    model_disturbance,
    observer_eigenvalues,
)
from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.pid_controller import PidController
from quadcosim.scenarios.experiments.timing_points import KernelInputs
from quadcosim.timing.calibration.harness_data import kernel_points_header

KERNEL_ROWS_CYCLE = (11, 21, 31, 16)
"""Reference rows mpc_prepare builds at step k: KERNEL_ROWS_CYCLE[k % 4] (Np + 1 for Np 10,
20, 30, and 15)."""
HELD_OUT_PHASE = 3
"""Steps with k % 4 == 3 are held out of the fit (so are the 16-row builds)."""
OUTPUT_GROUPS = (("u_pid", 4), ("rotor_thrusts", 4), ("model_disturbance", 4), ("alpha", 1))
"""What the kernel harness prints per step (its "outputs" line), in order."""


def kernel_header(inputs: KernelInputs, table: FuzzyTable) -> str:
    """kernel_points.h for the recorded inputs, the flown configuration and the fuzzy table."""
    config, vehicle = inputs.config, inputs.config.vehicle
    loop = AttitudeLoop(config.attitude, vehicle)
    gains = config.position_pid
    keep = float(observer_eigenvalues(config)[0])
    fuzzy = table.c_layout()
    steps, rows, _ = inputs.previews.shape
    scalars = {
        "MASS_KG": vehicle.mass_kg,
        "GRAVITY_M_S2": vehicle.gravity_m_s2,
        "MIN_THRUST_FRACTION": attitude.MIN_THRUST_FRACTION,
        "MAX_TILT_RAD": gains.max_tilt_rad,
        "CONTROL_PERIOD_S": config.control_period_s,
        "ARM_LENGTH_M": vehicle.arm_length_m,
        "TORQUE_COEFF_M": vehicle.torque_coeff_m,
        "MAX_ROTOR_THRUST_N": vehicle.max_rotor_thrust_n,
        "IXX_MINUS_IYY": vehicle.ixx_kg_m2 - vehicle.iyy_kg_m2,
        "IZZ_KG_M2": vehicle.izz_kg_m2,
        "OBSERVER_MIN_THRUST_FRACTION": disturbance_observer.MIN_THRUST_FRACTION,
        "OBSERVER_KEEP": keep,
        "OBSERVER_TAKE": 1.0 - keep,
        "K_INTEGRAL_LIMIT": gains.integral_limit_m_s2,
        "KP0": gains.kp_1_s2,
        "KI0": gains.ki_1_s3,
        "KD0": gains.kd_1_s,
        "TRIGGER_DELTA_M": config.trigger.delta_m,
        "TRIGGER_SIGMA": config.trigger.sigma,
        "FUZZY_INV_ERROR_SCALE": fuzzy["inv_error_scale"],
        "FUZZY_INV_RATE_SCALE": fuzzy["inv_rate_scale"],
    }
    integers = {
        "CONTROL_HORIZON": config.mpc.control_horizon_steps,
        "KERNEL_STEPS": steps,
        "KERNEL_MAX_ROWS": rows,
        "FUZZY_BUCKETS_PER_UNIT": int(fuzzy["buckets_per_unit"]),
        "FUZZY_CELLS_PER_INTERVAL": int(fuzzy["cells_per_interval"]),
        "FUZZY_OUTPUTS": len(fuzzy["values"]),
        "FUZZY_N": len(fuzzy["nodes"]),
    }
    arrays = {
        "INERTIA": np.array(loop.inertia),
        "ATTITUDE_KP": np.array(loop.kp),
        "ATTITUDE_KD": np.array(loop.kd),
        "K_OUTPUT_LIMIT": np.array([math.inf, math.inf, gains.max_vertical_accel_m_s2]),
        "FUZZY_NODES": fuzzy["nodes"],
        "FUZZY_INV_WIDTH": fuzzy["inv_width"],
        "FUZZY_VALUES": fuzzy["values"],
        "KERNEL_STATES": inputs.states,
        "KERNEL_PREVIEW": inputs.previews,
    }
    int_arrays = {
        "FUZZY_BUCKET_CELL": fuzzy["bucket_cell"],
        "KERNEL_ROWS": np.array([KERNEL_ROWS_CYCLE[k % 4] for k in range(steps)]),
    }
    if rows < max(KERNEL_ROWS_CYCLE):
        raise ValueError(f"the kernel flight's previews have {rows} rows, fewer than needed")
    return kernel_points_header(scalars, integers, arrays, int_arrays)


def python_outputs(inputs: KernelInputs, table: FuzzyTable) -> np.ndarray:
    """(K, 13): what the Python computes on the recorded inputs, in OUTPUT_GROUPS order, with
    the same chain as the harness (a fresh PID channel at t_k = k Ts, the mixer, the observer
    fed the mixer's forward U)."""
    config = inputs.config
    pid = PidController(config, table, fusion_weight=True)
    mixer = Mixer(config.vehicle)
    observer = DisturbanceObserver(config, observer_eigenvalues(config))
    rows = []
    for k, (state, preview) in enumerate(inputs.records):
        u_pid = np.array(pid.thrust_torque(k * config.control_period_s, state, preview))
        thrusts = mixer.rotor_thrusts(u_pid)
        estimate = observer.update(state)
        disturbance = model_disturbance(estimate, config.vehicle.gravity_m_s2)
        observer.applied(mixer.thrust_torque(thrusts))
        rows.append(np.concatenate([u_pid, thrusts, disturbance, [pid.fusion_weight()]]))
    return np.array(rows)


def harness_outputs(lines: list[str]) -> np.ndarray:
    """(K, 13): the harness's "outputs" lines, floats from their IEEE bits."""
    rows = []
    for line in lines:
        fields = line.split()
        if fields and fields[0] == "outputs":
            rows.append([struct.unpack(">f", bytes.fromhex(h))[0] for h in fields[2:]])
    return np.array(rows)


def twin_differences(python: np.ndarray, harness: np.ndarray) -> dict[str, float]:
    """Per output group, the largest |C - Python| over the steps relative to the group's
    largest |Python| value."""
    if python.shape != harness.shape:
        raise ValueError(f"the harness printed {harness.shape} outputs, the Python {python.shape}")
    differences, start = {}, 0
    for name, width in OUTPUT_GROUPS:
        py, c = python[:, start : start + width], harness[:, start : start + width]
        differences[name] = float(np.abs(c - py).max() / max(np.abs(py).max(), 1e-12))
        start += width
    return differences
