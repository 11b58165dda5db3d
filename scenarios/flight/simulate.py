"""The simulation loop: the plant FMU stepped each period, asking the controller via a transport."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from quadcosim.contract import (
    ActuatorOutput,
    FlightObserver,
    ReferencePreview,
    Transport,
    VehicleState,
)
from quadcosim.errors import FlightFailed, InputError
from quadcosim.fmu.integration import DEFAULT_INTEGRATION_STEP_S
from quadcosim.fmu.plant import Plant, PlantDiverged, PlantError
from quadcosim.registry import LOCKSTEP
from quadcosim.scenarios.flight.compiled_flight import compiled_flight, replay_steps
from quadcosim.scenarios.flight.flight_record import (
    ABORTED,
    BYTES_PER_VALUE,
    COMPLETED,
    DIVERGED,
    INTERRUPTED,
    RUNNING,
    FlightRecord,
    record_bytes,
)
from quadcosim.scenarios.spec.dryden import DrydenSpec
from quadcosim.scenarios.spec.scenario import Scenario
from quadcosim.scenarios.spec.trajectory import preview

ProgressCallback = Callable[[int, int], None]
MEMORY_FRACTION = 0.25
"""A flight may use at most this fraction of the machine's memory (checked before it starts)."""
MAX_PREVIEW_ROWS = 64
REFERENCE_VALUES_PER_ROW = 12
DRYDEN_VALUES_PER_STEP = 24
GIB = 1 << 30


class FlightEnded(FlightFailed):
    """The flight stopped before its last step; `record` holds the steps flown and says how
    (record.status, record.message)."""

    def __init__(self, record: FlightRecord) -> None:
        super().__init__(f"flight {record.status} {record.message}")
        self.record = record


class FlightAborted(FlightEnded):
    """The flight could not go on: the link, the plant or the controller failed."""


class FlightDiverged(FlightEnded):
    """The vehicle diverged: a non-finite state, or a position error past the bound."""


class FlightInterrupted(KeyboardInterrupt):
    """The user stopped the flight (SIGINT, SIGTERM); `record` holds the steps flown. A
    KeyboardInterrupt, so whatever called the flight stops too."""

    def __init__(self, record: FlightRecord) -> None:
        super().__init__(f"flight interrupted {record.message}")
        self.record = record


def flight_memory_bytes(scenario: Scenario, preview_rows: int = MAX_PREVIEW_ROWS) -> int:
    """Memory [bytes] a flight of `scenario` needs at its peak: record, reference table, wind."""
    dryden = sum(isinstance(d, DrydenSpec) for d in scenario.disturbances)
    per_step = REFERENCE_VALUES_PER_ROW + dryden * DRYDEN_VALUES_PER_STEP
    tables = (scenario.steps + preview_rows) * per_step * BYTES_PER_VALUE
    return record_bytes(scenario.steps) + tables


def check_memory(scenario: Scenario, preview_rows: int = MAX_PREVIEW_ROWS) -> None:
    """InputError, before anything is allocated, when a flight needs more than
    MEMORY_FRACTION of this machine's memory."""
    needed = flight_memory_bytes(scenario, preview_rows)
    limit = MEMORY_FRACTION * os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    if needed > limit:
        raise InputError(
            f"{scenario.source}: a flight of {scenario.steps} steps ({scenario.duration_s:g} s at "
            f"{scenario.control_period_s:g} s) needs about {needed / GIB:.1f} GiB, more than "
            f"the limit of {MEMORY_FRACTION:g} of this machine's memory ({limit / GIB:.1f} GiB); "
            "fly a shorter duration or a longer control period"
        )


class _PositionDiverged(Exception):
    """Raised inside the loop when the position error passes the scenario's bound."""


def reference_table(scenario: Scenario, rows: int) -> ReferencePreview:
    """The scenario's reference at t = k Ts, k = 0..steps + rows - 1 (computed once per flight)."""
    return preview(
        scenario.build_trajectory(), 0.0, scenario.steps + rows, scenario.control_period_s
    )


def preview_at(table: ReferencePreview, step: int, rows: int) -> ReferencePreview:
    """Rows step..step+rows-1 of a reference table (views, no copy)."""
    return table.window(step, rows)


def simulate(
    scenario: Scenario,
    transport: Transport,
    *,
    fmu_path: Path | None = None,
    progress: ProgressCallback | None = None,
    observers: Sequence[FlightObserver] = (),
    plant: Plant | None = None,
) -> FlightRecord:
    """Fly the scenario with the controller behind `transport`; returns the flight record.

    The plant starts in the scenario's initial state (default: at rest at the reference's first
    point). `wall_s` counts the flight itself, from after transport.start() (which may spawn the
    controller process) to the last step, before transport.close(). A flight that cannot go on
    raises FlightAborted, one that diverges FlightDiverged, one the user stops
    FlightInterrupted; each carries the record of the completed steps and says why at which
    step, so nothing already flown is lost. `observers` watch every step and the flight's events.
    `plant`: an open Plant of this control period to fly (re-initialised with the scenario's
    vehicle and initial state, left open), instead of a new instance of the scenario's plant
    FMU (`[plant] fmu`), else of `fmu_path`'s (default: ours).
    """
    steps, ts = scenario.steps, scenario.control_period_s
    rows = transport.preview_steps
    check_memory(scenario, rows)
    table = reference_table(scenario, rows)
    reference_m = table.position_m
    bound_sq_m2 = scenario.divergence_error_m**2
    wind = scenario.build_wind()
    record = FlightRecord(steps)
    grid_steps = getattr(transport, "grid_steps", None)  # a TimedTransport's
    if grid_steps is not None:  # loaded here, not in the flight's wall time: a flight on a
        # flight computer only (its task programs load every controller's modules)
        from quadcosim.scenarios.flight.compiled_timed import compiled_timed_flight
    response_ms = getattr(transport, "response_ms", 0.0 if transport.name == LOCKSTEP else math.nan)
    plant_step_s = ts if grid_steps is None else ts / grid_steps
    with _flight_plant(plant, scenario, fmu_path, plant_step_s) as plant:
        state = plant.reset(scenario.initial_state())
        transport.start()  # may spawn a controller process: not part of the flight's wall time
        record.status = RUNNING
        _tell(observers, "started", 0, 0.0, f"{scenario.name}: {steps} steps of {ts:g} s")
        wall_start = time.perf_counter()
        try:
            if grid_steps is None:
                compiled = compiled_flight(
                    scenario.step, transport, plant, table, wind, record, bound_sq_m2, response_ms
                )
            else:
                compiled = compiled_timed_flight(
                    scenario.step, transport, plant, table, wind, record, bound_sq_m2
                )
            k = 0
            while k < steps:
                if compiled is not None and not compiled.python_next:
                    start, k = k, compiled.fly(k)
                    replay_steps(observers, record, start, k - compiled.diverged, plant)
                    if compiled.diverged:
                        error_m = plant.state().position_m - reference_m[k]
                        raise _PositionDiverged(_divergence(error_m, scenario.divergence_error_m))
                    if progress is not None:
                        progress(k, steps)
                    if not compiled.python_next:
                        continue
                    compiled.python_next = False
                    state = plant.state()
                t = k * ts
                reference = preview_at(table, k, rows)
                if grid_steps is None:
                    output = transport.exchange(k, t, state, reference)
                    force = wind.force_n(t, state.position_m)
                    _record_step(record, k, t, state, reference, output, force, response_ms)
                    state = plant.step(output.rotor_thrusts_n, force)
                else:
                    timed = transport.exchange_timed(k, t, state, reference)
                    force = wind.force_n(t, state.position_m)
                    sampled, offset = state, 0
                    while True:
                        state = _step_grid(plant, timed.changes, offset, timed.sample_at, force, k)
                        if timed.sample_at >= grid_steps:
                            break
                        offset = timed.sample_at
                        timed = transport.resume(offset, state)
                    output = timed.applied
                    _record_step(record, k, t, sampled, reference, output, force, timed.response_ms)
                record.completed_steps = k + 1
                error_m = state.position_m - reference_m[k + 1]
                if not error_m @ error_m <= bound_sq_m2:  # also false for NaN
                    raise _PositionDiverged(_divergence(error_m, scenario.divergence_error_m))
                for observer in observers:
                    observer.step(k, t, state, output)
                if progress is not None:
                    progress(k + 1, steps)
                k += 1
            record.wall_s = time.perf_counter() - wall_start
            record.status, record.message = COMPLETED, f"after {steps} steps ({steps * ts:g} s)"
        except (Exception, KeyboardInterrupt) as error:
            record.wall_s = time.perf_counter() - wall_start
            raise _ended(record, error, ts, observers) from error
        finally:
            transport.close()  # stopping a controller process is not part of the flight either
    _tell(observers, COMPLETED, steps, steps * ts, record.message)
    return record


def integration_step_s(plant_step_s: float) -> float:
    """The FMU's internal step h_internal [s] for a communication step [s]: the bench's
    DEFAULT_INTEGRATION_STEP_S, or a finer flight computer grid (a communication step is a whole
    number of internal ones)."""
    return min(DEFAULT_INTEGRATION_STEP_S, plant_step_s)


def given_plant_fmu(
    scenario: Scenario, fmu_path: Path | None, plant: Plant | None = None
) -> Path | None:
    """The plant FMU a flight is given to fly, as simulate picks it: the open plant's, else the
    scenario's own (`[plant] fmu`, --plant-fmu), else `fmu_path`; None: ours."""
    if plant is not None:
        return plant.fmu_path
    return scenario.plant_fmu or fmu_path


def new_plant(scenario: Scenario, fmu_path: Path | None, step_s: float | None = None) -> Plant:
    """The plant a flight of `scenario` flies (given_plant_fmu), not yet open: its vehicle,
    stepped at step_s [s] (default the scenario's plant step: the control period, or a flight
    computer's grid) on the internal step that fits it, mapped by the scenario's plant
    interface."""
    step_s = scenario.plant_step_s if step_s is None else step_s
    return Plant(
        scenario.plant_params(),
        fmu_path=given_plant_fmu(scenario, fmu_path),
        step_s=step_s,
        integration_step_s=integration_step_s(step_s),
        variables=scenario.plant_variables,
    )


@contextmanager
def _flight_plant(
    plant: Plant | None, scenario: Scenario, fmu_path: Path | None, step_s: float
) -> Iterator[Plant]:
    """A given open plant of communication step step_s [s] set to the scenario's vehicle (left
    open), else a new one (closed after the flight)."""
    if plant is None:
        with new_plant(scenario, fmu_path, step_s) as new:
            yield new
        return
    if not math.isclose(plant.step_s, step_s):
        raise InputError(f"the plant steps {plant.step_s:g} s; the scenario needs {step_s:g} s")
    plant.params = scenario.plant_params()
    yield plant


def _step_grid(
    plant: Plant,
    changes: tuple[tuple[int, np.ndarray], ...],
    start: int,
    stop: int,
    force: np.ndarray,
    step: int,
) -> VehicleState:
    """Grid steps start..stop - 1 of a control period on a flight computer's grid, the rotor
    thrusts changing where `changes` says (TimedOutput, the first at `start`), the wind force
    held; the state at `stop`. Each run of unchanged thrusts is one Plant call (one doStep for
    our FMU), the outputs read after the last. A plant that refuses the flight's first grid
    step is an InputError naming it."""
    step_outputs = plant.step_outputs
    first = start
    if step == 0 and start == 0:
        _first_grid_step(plant, changes[0][1], force)
        first = 1
    ends = [at for at, _ in changes[1:]]
    ends.append(stop)
    last = len(changes) - 1
    for index, ((at, thrusts), end) in enumerate(zip(changes, ends, strict=True)):
        held = end - max(at, first)
        if held > 0:  # the last run steps (its end is stop), unless the first grid step did
            step_outputs(thrusts, force, held, index == last)
    return plant.state()


def _first_grid_step(plant: Plant, thrusts: np.ndarray, force: np.ndarray) -> None:
    try:
        plant.step_outputs(thrusts, force)
    except PlantError as error:
        if isinstance(error, PlantDiverged):
            raise
        raise InputError(
            f"the plant FMU {plant.fmu_path or 'Quadrotor.fmu'} cannot step the flight "
            f"computer's grid of {plant.step_s:g} s: {error}"
        ) from error


def _divergence(error_m: np.ndarray, bound_m: float) -> str:
    return (
        f"position error {float(np.linalg.norm(error_m)):.4g} m passed the divergence bound "
        f"divergence_error_m = {bound_m:g} m"
    )


def _ended(
    record: FlightRecord,
    error: BaseException,
    ts: float,
    observers: Sequence[FlightObserver],
) -> FlightEnded | FlightInterrupted:
    """The exception that ends the flight: the record says how, at which step, and why. An
    interrupt that comes once every step is flown (in the last progress report, or, with the
    compiled step, after its last chunk) ends a completed flight: it is still raised, so the
    caller stops, but the record says completed."""
    k = record.completed_steps
    if isinstance(error, KeyboardInterrupt) and k == record.steps:
        record.status, record.message = COMPLETED, f"after {k} steps ({k * ts:g} s)"
        _tell(observers, COMPLETED, k, k * ts, record.message)
        return FlightInterrupted(record.truncated())
    if isinstance(error, _PositionDiverged | PlantDiverged):
        status, kind = DIVERGED, FlightDiverged
    elif isinstance(error, KeyboardInterrupt):
        status, kind = INTERRUPTED, FlightInterrupted
    else:
        status, kind = ABORTED, FlightAborted
    why = str(error) or ("by the user" if status == INTERRUPTED else type(error).__name__)
    record.status = status
    record.message = f"at step {k} (t = {k * ts:.2f} s): {why}"
    _tell(observers, status, k, k * ts, why)  # the step is the event's own: not twice
    return kind(record.truncated())


def _tell(
    observers: Sequence[FlightObserver], kind: str, step: int, t_s: float, message: str
) -> None:
    for observer in observers:
        observer.event(kind, step, t_s, message)


def _record_step(
    record: FlightRecord,
    k: int,
    t: float,
    state: VehicleState,
    reference: ReferencePreview,
    output: ActuatorOutput,
    force: np.ndarray,
    response_ms: float,
) -> None:
    """Record step k: one keyword per field of FlightRecord (vectors as lists: the fastest)."""
    command = output.command
    record.record_step(
        k,
        time_s=t,
        position_m=state.position_m.tolist(),
        velocity_m_s=state.velocity_m_s.tolist(),
        euler_rad=state.euler_rad.tolist(),
        body_rates_rad_s=state.body_rates_rad_s.tolist(),
        reference_m=reference.position_m[0].tolist(),
        reference_velocity_m_s=reference.velocity_m_s[0].tolist(),
        wind_force_n=force.tolist(),
        thrust_torque=command.thrust_torque.tolist(),
        rotor_thrusts_n=output.rotor_thrusts_n.tolist(),
        alpha=command.alpha,
        mpc_triggered=command.mpc_triggered,
        mpc_solve_ms=command.mpc_solve_ms,
        controller_ms=output.controller_ms,
        response_ms=response_ms,
        gains=command.gains,
    )
