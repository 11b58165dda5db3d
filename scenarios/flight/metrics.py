"""Flight metrics (docs/metrics.md): pure functions on the arrays of one run, and compute_metrics.

Inputs, one row per control step k (times t_k, world frame, z up): position p_k and reference
r_k [m], shape (N, 3); error e_k = p_k − r_k. Controller diagnostics, one entry per control step
(M of them, usually M = N): whether the MPC QP was solved, its solve time [ms] (read only where
it solved), the controller's total compute time for the step [ms].

    rmse_x_m, rmse_y_m, rmse_z_m   sqrt(mean_k e_{k,i}²) per axis
    rmse_m                         sqrt(mean_k |e_k|² / 3)  (composite: RMS over all three axes;
                                   rmse_m² is the mean of the three per-axis rmse²)
    max_error_m                    max_k |e_k|
    peak_deviation_m               max |z_k − z_ref,k| over t_k ≥ t_pulse
    recovery_time_s                t_r − t_pulse, t_r the earliest sample time ≥ t_pulse from
                                   which |z − z_ref| ≤ 0.02 m holds at every sample to the end;
                                   0 if the error never leaves the band after the onset, NaN if
                                   it is still outside the band at the last sample (no recovery)
    steady_state_error_m           mean |e_k| over t_k ≥ t_last − 5 s (t_last the last sample time)
    rmse_settled_m                 rmse_m over t_k ≥ 2 s
    mpc_trigger_rate               (number of steps where the MPC solved) / M
    mpc_solve_ms_mean, _max        mean and max solve time over the steps where it solved;
                                   NaN when it never solved (not applicable, e.g. PID)
    controller_ms_per_step         sum of controller compute time / M  [ms]
    wall_s                         wall-clock time of the run [s], as given
    realtime_factor                simulated duration / wall_s  (> 1: faster than real time)

Without a pulse onset, peak_deviation_m and recovery_time_s are NaN. Window edges use a tolerance
of WINDOW_TOLERANCE_S so that t = k·Ts on an edge counts as inside. |·| is the Euclidean norm.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from quadcosim.limits import Limit

RECOVERY_BAND_M = 0.02
STEADY_WINDOW_S = 5.0
SETTLE_TIME_S = 2.0
WINDOW_TOLERANCE_S = 1e-9
AXES = 3

FLIGHT_METRICS = (
    "rmse_x_m",
    "rmse_y_m",
    "rmse_z_m",
    "rmse_m",
    "max_error_m",
    "peak_deviation_m",
    "recovery_time_s",
    "steady_state_error_m",
    "rmse_settled_m",
    "mpc_trigger_rate",
)
"""What the flight itself decides: the same for the same flight on any machine, at any load."""
TIMING_METRICS = (
    "mpc_solve_ms_mean",
    "mpc_solve_ms_max",
    "controller_ms_per_step",
    "wall_s",
    "realtime_factor",
)
"""How fast it was computed: wall-clock measurements, different every run."""
METRIC_NAMES = FLIGHT_METRICS + TIMING_METRICS
"""The keys of compute_metrics' result, in this order (the result.json "metrics" keys)."""
METRIC_LIMITS = {name: Limit(0.0, math.inf) for name in METRIC_NAMES} | {
    "mpc_trigger_rate": Limit(0.0, 1.0)
}
"""The values a metric may have where it applies (else NaN): every one is a norm, a time or a
rate, >= 0 and finite; the trigger rate is a fraction of the steps."""


def rmse_axes_m(error_m: np.ndarray) -> np.ndarray:
    """Per-axis RMS of an (N, 3) error [m], shape (3,)."""
    return np.sqrt(np.mean(np.square(error_m), axis=0))


def rmse_composite_m(error_m: np.ndarray) -> float:
    """RMS over time of the 3-D error norm divided by √3 [m] (NaN for no rows)."""
    if len(error_m) == 0:
        return math.nan
    return float(np.sqrt(np.mean(np.sum(np.square(error_m), axis=1)) / AXES))


def max_error_m(error_m: np.ndarray) -> float:
    """Largest 3-D error norm [m]."""
    return float(np.max(np.linalg.norm(error_m, axis=1)))


def peak_deviation_m(time_s: np.ndarray, altitude_error_m: np.ndarray, onset_s: float) -> float:
    """Largest |z − z_ref| [m] at samples t ≥ onset_s (NaN if there are none)."""
    after = time_s >= onset_s - WINDOW_TOLERANCE_S
    return float(np.max(np.abs(altitude_error_m[after]))) if np.any(after) else math.nan


def recovery_time_s(
    time_s: np.ndarray,
    altitude_error_m: np.ndarray,
    onset_s: float,
    band_m: float = RECOVERY_BAND_M,
) -> float:
    """Time from onset_s until |z − z_ref| ≤ band_m for good [s]; NaN if it never gets back."""
    after = np.flatnonzero(time_s >= onset_s - WINDOW_TOLERANCE_S)
    if len(after) == 0:
        return math.nan
    outside = np.flatnonzero(np.abs(altitude_error_m[after]) > band_m)
    if len(outside) == 0:
        return 0.0
    last_outside = after[outside[-1]]
    if last_outside == len(time_s) - 1:
        return math.nan
    return float(time_s[last_outside + 1] - onset_s)


def steady_state_error_m(
    time_s: np.ndarray, error_m: np.ndarray, window_s: float = STEADY_WINDOW_S
) -> float:
    """Mean 3-D error norm [m] over the samples within window_s of the last sample time."""
    inside = time_s >= time_s[-1] - window_s - WINDOW_TOLERANCE_S
    return float(np.mean(np.linalg.norm(error_m[inside], axis=1)))


def rmse_settled_m(
    time_s: np.ndarray, error_m: np.ndarray, settle_time_s: float = SETTLE_TIME_S
) -> float:
    """Composite RMSE [m] over samples t ≥ settle_time_s (NaN if there are none)."""
    return rmse_composite_m(error_m[time_s >= settle_time_s - WINDOW_TOLERANCE_S])


def mpc_statistics(mpc_triggered: np.ndarray, mpc_solve_ms: np.ndarray) -> dict[str, float]:
    """Trigger rate and solve-time mean/max [ms] over solved steps (NaN when none solved)."""
    solved = mpc_solve_ms[mpc_triggered]
    return {
        "mpc_trigger_rate": float(np.count_nonzero(mpc_triggered) / len(mpc_triggered)),
        "mpc_solve_ms_mean": float(np.mean(solved)) if len(solved) else math.nan,
        "mpc_solve_ms_max": float(np.max(solved)) if len(solved) else math.nan,
    }


def _array(
    name: str, value: ArrayLike, shape_text: str, ndim: int, dtype: type = float
) -> np.ndarray:
    array = np.asarray(value, dtype=dtype)
    if array.ndim != ndim or (ndim == 2 and array.shape[1] != AXES) or len(array) == 0:
        raise ValueError(f"{name} must have shape {shape_text}, got {array.shape}")
    return array


def _checked_inputs(time_s, position_m, reference_m, mpc_triggered, mpc_solve_ms, controller_ms):
    time = _array("time_s", time_s, "(N,) with N >= 1", 1)
    position = _array("position_m", position_m, "(N, 3)", 2)
    reference = _array("reference_m", reference_m, "(N, 3)", 2)
    for name, array in (("position_m", position), ("reference_m", reference)):
        if len(array) != len(time):
            raise ValueError(f"{name} must have {len(time)} rows like time_s, got {len(array)}")
    if not (np.all(np.isfinite(time)) and np.all(np.diff(time) > 0.0)):
        raise ValueError("time_s must be finite and strictly increasing")
    triggered = np.asarray(mpc_triggered)
    if triggered.dtype != bool:
        raise ValueError(f"mpc_triggered must be booleans, got dtype {triggered.dtype}")
    triggered = _array("mpc_triggered", triggered, "(M,) with M >= 1", 1, bool)
    solve = _array("mpc_solve_ms", mpc_solve_ms, "(M,)", 1)
    compute = _array("controller_ms", controller_ms, "(M,)", 1)
    for name, array in (("mpc_solve_ms", solve), ("controller_ms", compute)):
        if len(array) != len(triggered):
            raise ValueError(
                f"{name} must have {len(triggered)} entries like mpc_triggered, got {len(array)}"
            )
    return time, position, reference, triggered, solve, compute


def compute_metrics(
    time_s: ArrayLike,
    position_m: ArrayLike,
    reference_m: ArrayLike,
    *,
    mpc_triggered: ArrayLike,
    mpc_solve_ms: ArrayLike,
    controller_ms: ArrayLike,
    wall_s: float,
    duration_s: float,
    pulse_onset_s: float | None = None,
    recovery_band_m: float = RECOVERY_BAND_M,
    steady_window_s: float = STEADY_WINDOW_S,
    settle_time_s: float = SETTLE_TIME_S,
) -> dict[str, float]:
    """All docs/metrics.md metrics of one run, keyed as METRIC_NAMES (see the module docstring).

    time_s (N,) [s]; position_m, reference_m (N, 3) [m]; mpc_triggered (M,) bool;
    mpc_solve_ms, controller_ms (M,) [ms]; wall_s > 0 [s] the run's wall-clock time;
    duration_s > 0 [s] the simulated duration (steps × control period); pulse_onset_s [s] the
    disturbance pulse's start, or None. Raises ValueError on bad shapes or values.
    """
    time, position, reference, triggered, solve, compute = _checked_inputs(
        time_s, position_m, reference_m, mpc_triggered, mpc_solve_ms, controller_ms
    )
    for name, value in (("wall_s", wall_s), ("duration_s", duration_s)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be > 0, got {value!r}")
    error = position - reference
    rmse = rmse_axes_m(error)
    metrics = {
        "rmse_x_m": float(rmse[0]),
        "rmse_y_m": float(rmse[1]),
        "rmse_z_m": float(rmse[2]),
        "rmse_m": rmse_composite_m(error),
        "max_error_m": max_error_m(error),
    }
    if pulse_onset_s is None:
        metrics["peak_deviation_m"] = metrics["recovery_time_s"] = math.nan
    else:
        metrics["peak_deviation_m"] = peak_deviation_m(time, error[:, 2], pulse_onset_s)
        metrics["recovery_time_s"] = recovery_time_s(
            time, error[:, 2], pulse_onset_s, recovery_band_m
        )
    metrics["steady_state_error_m"] = steady_state_error_m(time, error, steady_window_s)
    metrics["rmse_settled_m"] = rmse_settled_m(time, error, settle_time_s)
    metrics.update(mpc_statistics(triggered, solve))
    metrics["controller_ms_per_step"] = float(np.sum(compute) / len(compute))
    metrics["wall_s"] = float(wall_s)
    metrics["realtime_factor"] = float(duration_s / wall_s)
    return {name: metrics[name] for name in METRIC_NAMES}
