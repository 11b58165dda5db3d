"""Metrics on hand-computed signals (definitions in scenarios/flight/metrics.py and
docs/metrics.md)."""

import math

import numpy as np
import pytest

from quadcosim.scenarios.flight.metrics import (
    METRIC_NAMES,
    compute_metrics,
    recovery_time_s,
    rmse_composite_m,
)

DT_S = 0.01
TIME_S = np.arange(2001) * DT_S  # 0.00 .. 20.00 s
STEPS = len(TIME_S)


def run(error_m: np.ndarray, **overrides) -> dict[str, float]:
    """Metrics of a flight whose position is reference + error_m, with controller defaults."""
    reference = np.column_stack([np.sin(TIME_S), np.cos(TIME_S), 1.0 + 0.0 * TIME_S])
    kwargs = {
        "mpc_triggered": np.zeros(STEPS, bool),
        "mpc_solve_ms": np.zeros(STEPS),
        "controller_ms": np.ones(STEPS),
        "wall_s": 2.0,
        "duration_s": 20.0,
    }
    kwargs.update(overrides)
    return compute_metrics(TIME_S, reference + error_m, reference, **kwargs)


def constant_error(x: float, y: float, z: float) -> np.ndarray:
    return np.tile([x, y, z], (STEPS, 1))


def test_constant_error_gives_hand_computed_rmse_and_max() -> None:
    metrics = run(constant_error(0.3, -0.4, 0.0))
    assert metrics["rmse_x_m"] == pytest.approx(0.3)
    assert metrics["rmse_y_m"] == pytest.approx(0.4)
    assert metrics["rmse_z_m"] == 0.0
    assert metrics["rmse_m"] == pytest.approx(0.5 / math.sqrt(3.0))
    assert metrics["max_error_m"] == pytest.approx(0.5)
    assert metrics["steady_state_error_m"] == pytest.approx(0.5)
    assert metrics["rmse_settled_m"] == pytest.approx(0.5 / math.sqrt(3.0))


def test_composite_rmse_is_the_rms_over_all_three_axes() -> None:
    error = np.column_stack(
        [0.1 * np.sin(TIME_S), 0.2 * np.sign(np.sin(3 * TIME_S)), 0.05 + 0.0 * TIME_S]
    )
    metrics = run(error)
    axes = np.array([metrics["rmse_x_m"], metrics["rmse_y_m"], metrics["rmse_z_m"]])
    assert metrics["rmse_m"] == pytest.approx(math.sqrt(np.mean(axes**2)))
    assert metrics["rmse_z_m"] == pytest.approx(0.05)
    assert metrics["max_error_m"] == pytest.approx(np.max(np.linalg.norm(error, axis=1)))


def test_max_error_is_the_largest_norm_not_the_largest_component() -> None:
    error = np.zeros((STEPS, 3))
    error[500] = [0.3, 0.3, 0.0]  # norm 0.424
    error[900] = [0.4, 0.0, 0.0]  # largest component, smaller norm
    assert run(error)["max_error_m"] == pytest.approx(math.hypot(0.3, 0.3))


def test_steady_state_error_averages_the_last_five_seconds() -> None:
    error = constant_error(0.0, 0.0, 1.0)
    error[TIME_S >= 15.0 - 1e-9] = [0.0, 0.12, 0.16]  # norm 0.2 from t = 15.00 s (501 samples)
    assert run(error)["steady_state_error_m"] == pytest.approx(0.2)
    assert run(error, steady_window_s=10.0)["steady_state_error_m"] == pytest.approx(
        (500 * 1.0 + 501 * 0.2) / 1001
    )


def test_settled_rmse_ignores_the_first_two_seconds() -> None:
    error = constant_error(0.0, 0.0, 0.0)
    error[TIME_S < 2.0 - 1e-9] = [5.0, 5.0, 5.0]
    error[TIME_S >= 2.0 - 1e-9] = [0.06, 0.0, 0.0]
    metrics = run(error)
    assert metrics["rmse_settled_m"] == pytest.approx(0.06 / math.sqrt(3.0))
    assert metrics["rmse_m"] > 1.0


def pulse_response(amplitude_m: float, decay_s: float) -> np.ndarray:
    """Altitude error 0 before 8 s, amplitude·exp(−(t−8)/decay) after."""
    z = np.where(TIME_S >= 8.0 - 1e-9, amplitude_m * np.exp(-(TIME_S - 8.0) / decay_s), 0.0)
    return np.column_stack([0.0 * TIME_S, 0.0 * TIME_S, -z])


def test_peak_deviation_and_recovery_of_a_decaying_pulse_response() -> None:
    metrics = run(pulse_response(0.1, 0.3), pulse_onset_s=8.0)
    # |e| = 0.1·exp(−τ/0.3) ≤ 0.02 from τ = 0.3·ln 5 = 0.483 s: first such sample is 8.49 s.
    assert metrics["peak_deviation_m"] == pytest.approx(0.1)
    assert metrics["recovery_time_s"] == pytest.approx(0.49)


def test_recovery_counts_from_the_last_exit_from_the_band() -> None:
    error = pulse_response(0.1, 0.3)
    error[(TIME_S > 12.0) & (TIME_S < 12.505), 2] = 0.05  # back outside 12.01 .. 12.50 s
    metrics = run(error, pulse_onset_s=8.0)
    assert metrics["recovery_time_s"] == pytest.approx(12.51 - 8.0)
    assert metrics["peak_deviation_m"] == pytest.approx(0.1)


def test_peak_ignores_errors_before_the_onset() -> None:
    error = pulse_response(0.1, 0.3)
    error[100, 2] = 0.9
    assert run(error, pulse_onset_s=8.0)["peak_deviation_m"] == pytest.approx(0.1)


def test_recovery_is_nan_when_never_back_and_zero_when_never_out() -> None:
    slow = run(pulse_response(0.1, 30.0), pulse_onset_s=8.0)
    assert math.isnan(slow["recovery_time_s"])
    small = run(pulse_response(0.015, 0.3), pulse_onset_s=8.0)
    assert small["recovery_time_s"] == 0.0
    assert small["peak_deviation_m"] == pytest.approx(0.015)
    assert math.isnan(recovery_time_s(TIME_S, np.zeros(STEPS), onset_s=30.0))  # no samples after


def test_recovery_band_is_a_parameter() -> None:
    metrics = run(pulse_response(0.1, 0.3), pulse_onset_s=8.0, recovery_band_m=0.05)
    # 0.1·exp(−τ/0.3) ≤ 0.05 from τ = 0.3·ln 2 = 0.208 s: first sample 8.21 s.
    assert metrics["recovery_time_s"] == pytest.approx(0.21)


def test_without_a_pulse_peak_and_recovery_are_nan() -> None:
    metrics = run(pulse_response(0.1, 0.3))
    assert math.isnan(metrics["peak_deviation_m"]) and math.isnan(metrics["recovery_time_s"])


def test_mpc_statistics_use_only_the_solved_steps() -> None:
    triggered = np.zeros(STEPS, bool)
    triggered[[3, 10, 20, 30]] = True
    solve = np.full(STEPS, 99.0)  # values on unsolved steps must be ignored
    solve[[3, 10, 20, 30]] = [1.0, 2.0, 3.0, 6.0]
    metrics = run(constant_error(0, 0, 0), mpc_triggered=triggered, mpc_solve_ms=solve)
    assert metrics["mpc_trigger_rate"] == pytest.approx(4 / STEPS)
    assert metrics["mpc_solve_ms_mean"] == pytest.approx(3.0)
    assert metrics["mpc_solve_ms_max"] == 6.0


def test_mpc_statistics_when_the_mpc_never_solves() -> None:
    metrics = run(constant_error(0, 0, 0))
    assert metrics["mpc_trigger_rate"] == 0.0
    assert math.isnan(metrics["mpc_solve_ms_mean"]) and math.isnan(metrics["mpc_solve_ms_max"])


def test_compute_time_wall_time_and_realtime_factor() -> None:
    controller = np.where(np.arange(STEPS) % 2 == 0, 1.0, 3.0)
    metrics = run(constant_error(0, 0, 0), controller_ms=controller, wall_s=4.0)
    assert metrics["controller_ms_per_step"] == pytest.approx(controller.sum() / STEPS)
    assert metrics["wall_s"] == 4.0
    assert metrics["realtime_factor"] == pytest.approx(5.0)


def test_result_has_exactly_the_spec_keys_in_order() -> None:
    assert tuple(run(constant_error(0, 0, 0))) == METRIC_NAMES
    assert len(METRIC_NAMES) == 15


def test_controller_arrays_may_have_their_own_length() -> None:
    metrics = run(
        constant_error(0, 0, 0),
        mpc_triggered=np.array([True, False]),
        mpc_solve_ms=np.array([2.0, 0.0]),
        controller_ms=np.array([1.0, 2.0]),
    )
    assert metrics["mpc_trigger_rate"] == 0.5 and metrics["controller_ms_per_step"] == 1.5


def test_composite_of_no_rows_is_nan() -> None:
    assert math.isnan(rmse_composite_m(np.zeros((0, 3))))


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"mpc_triggered": np.zeros(STEPS)}, "mpc_triggered must be booleans"),
        ({"mpc_solve_ms": np.zeros(STEPS - 1)}, "mpc_solve_ms must have"),
        ({"controller_ms": np.zeros((STEPS, 2))}, "controller_ms must have shape"),
        (
            {
                "mpc_triggered": np.zeros(0, bool),
                "mpc_solve_ms": np.zeros(0),
                "controller_ms": np.zeros(0),
            },
            "mpc_triggered must have shape",
        ),
        ({"wall_s": 0.0}, "wall_s must be > 0"),
        ({"duration_s": -20.0}, "duration_s must be > 0"),
    ],
)
def test_bad_controller_inputs_raise(overrides: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        run(constant_error(0, 0, 0), **overrides)


def test_bad_position_inputs_raise() -> None:
    kwargs = {
        "mpc_triggered": np.zeros(3, bool),
        "mpc_solve_ms": np.zeros(3),
        "controller_ms": np.zeros(3),
        "wall_s": 1.0,
        "duration_s": 1.0,
    }
    good = np.zeros((3, 3))
    with pytest.raises(ValueError, match="position_m must have shape"):
        compute_metrics([0.0, 1.0, 2.0], np.zeros((3, 2)), good, **kwargs)
    with pytest.raises(ValueError, match="reference_m must have 3 rows"):
        compute_metrics([0.0, 1.0, 2.0], good, np.zeros((2, 3)), **kwargs)
    with pytest.raises(ValueError, match="time_s must be finite and strictly increasing"):
        compute_metrics([0.0, 2.0, 1.0], good, good, **kwargs)
    with pytest.raises(ValueError, match="time_s must have shape"):
        compute_metrics(np.zeros((3, 1)), good, good, **kwargs)
