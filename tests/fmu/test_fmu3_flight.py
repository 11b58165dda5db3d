"""The FMI 3.0 build flies bit for bit as the FMI 2.0 one: the 20 s figure-8 (and the wind and
mismatch scenarios) with the parallel controller in-process, every recorded array equal."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quadcosim.scenarios.experiments.run import prepare_scenario, run_flight

# Every FlightRecord array that the plant or the controller determines; the timings
# (controller_ms, mpc_solve_ms, wall_s) are the machine's, not the flight's.
FLOWN = (
    "time_s",
    "position_m",
    "velocity_m_s",
    "euler_rad",
    "body_rates_rad_s",
    "reference_m",
    "reference_velocity_m_s",
    "wind_force_n",
    "thrust_torque",
    "rotor_thrusts_n",
    "alpha",
    "mpc_triggered",
    "gains",
)
TIMING_METRICS = (
    "mpc_solve_ms_mean",
    "mpc_solve_ms_max",
    "controller_ms_per_step",
    "wall_s",
    "realtime_factor",
)


@pytest.mark.parametrize("scenario", ["figure8", "continuous-wind", "mismatch"])
def test_fmi3_flies_bit_identically_to_fmi2(fmu_path: Path, fmu3_path: Path, scenario: str) -> None:
    flights = [
        run_flight(prepare_scenario(scenario), "parallel", fmu_path=path)
        for path in (fmu_path, fmu3_path)
    ]
    fmi2, fmi3 = (flight.record for flight in flights)
    assert fmi2.status == fmi3.status == "completed"
    assert fmi2.completed_steps == fmi3.completed_steps == 2000  # 20 s at 10 ms
    for name in FLOWN:
        np.testing.assert_array_equal(getattr(fmi3, name), getattr(fmi2, name), err_msg=name)
    metrics = [
        {k: v for k, v in flight.metrics.items() if k not in TIMING_METRICS} for flight in flights
    ]
    assert "rmse_m" in metrics[0] and metrics[0]["rmse_m"] > 0.0
    np.testing.assert_equal(metrics[1], metrics[0])  # NaN (no disturbance to recover from) too
