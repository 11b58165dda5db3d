"""The simulation loop: the plant FMU stepped each period, asking the controller via a transport."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from quadcosim.contract import ReferencePreview, Transport
from quadcosim.errors import FlightFailed
from quadcosim.fmu.plant import Plant
from quadcosim.scenarios.config import Scenario
from quadcosim.scenarios.flight import FlightRecord
from quadcosim.scenarios.trajectory import preview

ProgressCallback = Callable[[int, int], None]


class FlightAborted(FlightFailed):
    """The flight could not go on (transport or plant failure); `record` holds the steps flown."""

    def __init__(self, message: str, record: FlightRecord) -> None:
        super().__init__(message)
        self.record = record


def reference_table(scenario: Scenario, rows: int) -> ReferencePreview:
    """The scenario's reference at t = k Ts, k = 0..steps + rows - 1 (computed once per flight)."""
    return preview(
        scenario.build_trajectory(), 0.0, scenario.steps + rows, scenario.control_period_s
    )


def preview_at(table: ReferencePreview, step: int, rows: int) -> ReferencePreview:
    """Rows step..step+rows-1 of a reference table (views, no copy)."""
    end = step + rows
    return ReferencePreview(
        table.time_s[step:end],
        table.position_m[step:end],
        table.velocity_m_s[step:end],
        table.acceleration_m_s2[step:end],
        table.yaw_rad[step:end],
        table.yaw_rate_rad_s[step:end],
    )


def simulate(
    scenario: Scenario,
    transport: Transport,
    *,
    fmu_path: Path | None = None,
    progress: ProgressCallback | None = None,
) -> FlightRecord:
    """Fly the scenario with the controller behind `transport`; returns the flight record.

    The plant starts in the scenario's initial state (default: at rest at the reference's first
    point). `wall_s` counts the flight itself, from after transport.start() (which may spawn the
    controller process) to the last step, before transport.close(). On a transport or plant
    error the flight stops: FlightAborted carries the record of the completed steps and the
    reason, so nothing already flown is lost.
    """
    steps, ts = scenario.steps, scenario.control_period_s
    rows = transport.preview_steps
    table = reference_table(scenario, rows)
    wind = scenario.build_wind()
    record = FlightRecord(steps)
    plant = Plant(scenario.plant_params(), fmu_path=fmu_path, step_s=ts)
    with plant:
        state = plant.reset(scenario.initial_state())
        transport.start()  # may spawn a controller process: not part of the flight's wall time
        wall_start = time.perf_counter()
        try:
            for k in range(steps):
                t = k * ts
                reference = preview_at(table, k, rows)
                output = transport.exchange(k, t, state, reference)
                force = wind.force_n(t, state.position_m)
                _record_step(record, k, t, state, reference, output, force)
                state = plant.step(output.rotor_thrusts_n, force)
                record.completed_steps = k + 1
                if progress is not None:
                    progress(k + 1, steps)
            record.wall_s = time.perf_counter() - wall_start
            record.status = "completed"
        except Exception as error:
            record.wall_s = time.perf_counter() - wall_start
            record.status = (
                f"aborted at step {record.completed_steps} "
                f"(t = {record.completed_steps * ts:.2f} s): {error}"
            )
            raise FlightAborted(record.status, record.truncated()) from error
        finally:
            transport.close()  # stopping a controller process is not part of the flight either
    return record


def _record_step(
    record: FlightRecord,
    k: int,
    t: float,
    state,
    reference: ReferencePreview,
    output,
    force: np.ndarray,
) -> None:
    command = output.command
    record.time_s[k] = t
    record.position_m[k] = state.position_m
    record.velocity_m_s[k] = state.velocity_m_s
    record.euler_rad[k] = state.euler_rad
    record.body_rates_rad_s[k] = state.body_rates_rad_s
    record.reference_m[k] = reference.position_m[0]
    record.reference_velocity_m_s[k] = reference.velocity_m_s[0]
    record.wind_force_n[k] = force
    record.thrust_torque[k] = command.thrust_torque
    record.rotor_thrusts_n[k] = output.rotor_thrusts_n
    record.alpha[k] = command.alpha
    record.mpc_triggered[k] = command.mpc_triggered
    record.mpc_solve_ms[k] = command.mpc_solve_ms
    record.controller_ms[k] = output.controller_ms
    record.gains[k] = command.gains
