"""Flying a flight's steps compiled: chunks of control steps in one ctypes call each
(c/compiled_step.c), the plant FMU stepped through its own FMI functions, the record written
in place. simulate.py asks compiled_flight() for one and flies the chunks; where it does not
apply (it returns None) the Python loop flies every step.

The compiled step applies to the pid, parallel, mpc and cascade controllers (not the
offset-free ones) in process (InProcessTransport, no impaired link, the ideal flight computer)
on any plant FMU of the plant interface, FMI 2.0 or 3.0.
Between chunks the controller object and the Plant hold what Python would have left them
(controller/compiled_twins.py, fmu/c_interface.py), so a step Python must fly (one where it
raises) is flown by Python; where an MPC solves (the parallel controller's trigger fired, every
step of mpc and cascade) the chunk stops, Python solves with OSQP as the controller does, and the
next call finishes the step; and interrupts, observers and progress are served between chunks.
"""

from __future__ import annotations

import ctypes
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from quadcosim.contract import (
    ActuatorOutput,
    Command,
    FlightObserver,
    ReferencePreview,
    Transport,
    VehicleState,
)
from quadcosim.controller.compiled_stepper import compiled_controller
from quadcosim.controller.compiled_twins import CompiledPid
from quadcosim.fmu.plant import Plant
from quadcosim.registry import COMPILED_STEP
from quadcosim.scenarios.flight.compiled_library import load_library
from quadcosim.scenarios.flight.compiled_types import (
    RECORD_COLUMNS,
    STOP_DIVERGED,
    STOP_DONE,
    STOP_PYTHON,
    STOP_SOLVE,
    Flight,
)
from quadcosim.scenarios.flight.event_log import EventLog
from quadcosim.scenarios.flight.flight_record import FlightRecord
from quadcosim.scenarios.flight.inproc import InProcessTransport
from quadcosim.scenarios.spec.dryden import STEP_INDEX_TOLERANCE, DrydenForce
from quadcosim.scenarios.spec.wind import (
    TIME_TOLERANCE_S,
    ConstantForce,
    ForceSum,
    PulseForce,
    WindModel,
)

if TYPE_CHECKING:  # OSQP loads only for a controller that has an MPC
    from quadcosim.controller.compiled_mpc_twins import CompiledMpc

COMPILED_CONTROLLERS = (
    ("quadcosim.controller.pid_controller", "PidController"),
    ("quadcosim.controller.parallel", "ParallelController"),
    ("quadcosim.controller.mpc_controller", "MpcController"),
    ("quadcosim.controller.cascade", "CascadeController"),
)
"""The controllers the compiled step may fly, (module, class): tested without importing them
(loaded_class), so a PID flight loads no MPC (the offset-free ones and parallel's
fusion PID alone are refused by compiled_controller and compiled_mpc)."""
NO_SOLVE = ctypes.c_double(0.0)
CHUNK_STEPS = 200
"""Control steps per ctypes call: the Python around a call (~20 µs) costs ~0.1 µs a step, and
an interrupt, an observer or a progress bar waits at most one chunk (2 s of flight at 100 Hz,
a few ms of wall time)."""


def wind_table(wind: WindModel, steps: int, period_s: float) -> np.ndarray:
    """The force [N] (steps, 3) `wind` gives at t = k period_s, k = 0..steps - 1, as simulate
    asks it step by step (the models do not depend on the position), the same numbers: the
    models of spec/wind.py and spec/dryden.py as arrays, any other model called per step."""
    t_s = np.arange(steps) * period_s
    models = wind.models if isinstance(wind, ForceSum) else (wind,)
    total = np.zeros((steps, 3))
    for model in models:
        if isinstance(model, ConstantForce):
            total += model.force_n(0.0, np.zeros(3))
        elif isinstance(model, PulseForce):
            active = (model.start_s - TIME_TOLERANCE_S <= t_s) & (
                t_s < model.end_s - TIME_TOLERANCE_S
            )
            total += np.where(active[:, None], np.array(model.amplitude_n), 0.0)
        elif isinstance(model, DrydenForce):
            index = np.floor(t_s / model.dt_s + STEP_INDEX_TOLERANCE).astype(np.int64)
            total += model.sequence(int(index[-1]) + 1 if steps else 0)[index]
        else:
            zero = np.zeros(3)
            total += np.array([model.force_n(float(t), zero) for t in t_s]).reshape(steps, 3)
    return total


class CompiledFlight:
    """One flight's compiled chunks: fly(k) flies from step k on, as far as it may."""

    def __init__(
        self,
        pid: CompiledPid | CompiledMpc,
        plant: Plant,
        table: ReferencePreview,
        wind_n: np.ndarray,
        record: FlightRecord,
        bound_sq_m2: float,
        response_ms: float,
    ) -> None:
        self.pid = pid
        self.plant = plant
        self.record = record
        self.steps = record.steps
        interface = plant.c_interface()
        self.interface = interface
        columns = [
            np.ascontiguousarray(a, dtype=np.float64)
            for a in (
                table.position_m,
                table.velocity_m_s,
                table.acceleration_m_s2,
                table.yaw_rad,
                table.yaw_rate_rad_s,
            )
        ]
        self._keep = (*columns, wind_n)
        flight = Flight(
            component=interface.component,
            set_real=interface.set_real,
            do_step=interface.do_step,
            get_real=interface.get_real,
            fmi3=int(interface.fmi3),
            input_refs=ctypes.addressof(interface.input_refs),
            output_refs=ctypes.addressof(interface.output_refs),
            n_inputs=len(interface.input_refs),
            n_outputs=len(interface.output_refs),
            inputs=ctypes.addressof(interface.inputs),
            outputs=ctypes.addressof(interface.outputs),
            start_time_s=interface.start_time_s,
            step_s=interface.step_s,
            preview_rows=pid.controller.preview_steps,
            wind=wind_n.ctypes.data,
            bound_sq_m2=bound_sq_m2,
            response_ms=response_ms,
        )
        flight.state_index[:] = interface.state_index
        flight.ref_position, flight.ref_velocity, flight.ref_acceleration = (
            a.ctypes.data for a in columns[:3]
        )
        flight.ref_yaw, flight.ref_yaw_rate = columns[3].ctypes.data, columns[4].ctypes.data
        float_table, offsets = record.float_table()
        flight.table, flight.width = float_table.ctypes.data, float_table.shape[1]
        flight.offset[:] = [offsets.get(name, -1) for name in RECORD_COLUMNS]
        triggered = record.mpc_triggered
        flight.triggered = triggered.ctypes.data
        self.flight = flight
        self._fly_chunk = pid.library.fly_chunk
        parallel = None if pid.parallel is None else ctypes.byref(pid.parallel)
        self._args = (
            ctypes.byref(pid.params),
            ctypes.byref(pid.state),
            parallel,
            ctypes.byref(flight),
        )
        if pid.parallel is not None:
            pid.parallel.defer_solves = 1  # the MPC's solves: OSQP, in Python (pid.solve)
        self.table = table
        self.rows = pid.controller.preview_steps
        self.period_s = pid.params.control_period_s
        self.python_next = False
        """The last chunk stopped where Python flies the next step (it raises there); the
        caller clears it once Python flew it."""
        self.diverged = False
        """The last chunk's last step passed the divergence bound."""

    def fly(self, start: int) -> int:
        """Fly steps start.. to the chunk's end (record.completed_steps follows): the steps
        flown; raises the Plant's error where the plant refused. `python_next` says Python must
        fly the next step, `diverged` that the position error passed the bound."""
        flight, pid = self.flight, self.pid
        stop = min(start + CHUNK_STEPS, self.steps)
        before = flight.plant_steps = self.interface.steps_taken()  # Python may have stepped
        flight.completed_steps = start
        pid.load()
        try:
            self.interface.require_open()  # another thread may have closed it since
            self._fly_chunk(
                *self._args, ctypes.c_int64(start), ctypes.c_int64(stop), None, NO_SOLVE
            )
            while flight.stop == STOP_SOLVE:
                k = flight.completed_steps
                solve_ms = pid.solve(k * self.period_s, self.plant.state(), self.preview(k))
                u_mpc = ctypes.c_void_p(pid.first_input.ctypes.data)
                self.interface.require_open()
                self._fly_chunk(
                    *self._args,
                    ctypes.c_int64(k),
                    ctypes.c_int64(stop),
                    u_mpc,
                    ctypes.c_double(solve_ms),
                )
        finally:  # an interrupt after the call still finds the record and the plant as flown
            pid.store()
            self.interface.record_steps(flight.plant_steps - before)
            self.record.completed_steps = flight.completed_steps
        self.python_next, self.diverged = flight.stop == STOP_PYTHON, flight.stop == STOP_DIVERGED
        if flight.stop not in (STOP_DONE, STOP_DIVERGED, STOP_PYTHON):
            self.interface.raise_for(flight.failed_function, flight.fmi_status)
        return flight.completed_steps

    def preview(self, k: int) -> ReferencePreview:
        """The reference preview of step k, as simulate gives the controller."""
        return self.table.window(k, self.rows)


def compiled_flight(
    implementation: str,
    transport: Transport,
    plant: Plant,
    table: ReferencePreview,
    wind: WindModel,
    record: FlightRecord,
    bound_sq_m2: float,
    response_ms: float,
) -> CompiledFlight | None:
    """The compiled chunks of this flight, or None where the Python loop flies it: the Python
    step asked for (`implementation`), a controller or transport the compiled step does not
    fly, or no compiled library on this machine (load_library's notice says why)."""
    if implementation != COMPILED_STEP or type(transport) is not InProcessTransport:
        return None
    if transport.link is not None and transport.link.impaired:
        return None
    controller = transport.controller
    if not any(type(controller) is loaded_class(*named) for named in COMPILED_CONTROLLERS):
        return None
    library = load_library()
    if library is None:
        return None
    pid: CompiledPid | CompiledMpc | None = compiled_controller(
        library, controller, transport.mixer
    )
    if pid is None:
        from quadcosim.controller.compiled_mpc_twins import compiled_mpc  # an MPC is loaded

        pid = compiled_mpc(library, controller, transport.mixer)
    if pid is None:
        return None
    steps, period_s = record.steps, pid.params.control_period_s
    wind_n = np.ascontiguousarray(wind_table(wind, steps, period_s))
    return CompiledFlight(pid, plant, table, wind_n, record, bound_sq_m2, response_ms)


def loaded_class(module: str, name: str) -> type | None:
    """Class `name` of `module` if that module is loaded, else None (importing nothing).

    An object is an instance of a class only once the class's module is loaded, so a type test
    against it never needs the import: a PID flight never loads the MPC's modules (OSQP and
    scipy, about 0.2 s of CPU at each start of a process that flies one)."""
    loaded = sys.modules.get(module)
    return None if loaded is None else getattr(loaded, name, None)


def replay_steps(
    observers: Sequence[FlightObserver],
    record: FlightRecord,
    start: int,
    stop: int,
    plant: Plant,
) -> None:
    """Observers' step() for compiled steps start..stop-1, each with the state after the step
    and the step's output, rebuilt from the record (EventLog's steps are no events: skipped).
    An observer that raises at step k ends the flight there, as in the Python loop: the record
    keeps steps ..k (the chunk's later steps, flown already, are dropped)."""
    watching = [observer for observer in observers if type(observer) is not EventLog]
    if not watching or stop <= start:
        return
    r = record
    for k in range(start, stop):
        after = plant.state() if k + 1 >= stop else _state_at(r, k + 1)
        command = Command(
            r.thrust_torque[k].copy(),
            float(r.alpha[k]),
            bool(r.mpc_triggered[k]),
            float(r.mpc_solve_ms[k]),
            tuple(float(g) for g in r.gains[k]),
        )
        output = ActuatorOutput(r.rotor_thrusts_n[k].copy(), command, float(r.controller_ms[k]))
        try:
            for observer in watching:
                observer.step(k, float(r.time_s[k]), after, output)
        except BaseException:
            record.completed_steps = k + 1
            raise


def _state_at(record: FlightRecord, k: int) -> VehicleState:
    return VehicleState(
        record.position_m[k].copy(),
        record.velocity_m_s[k].copy(),
        record.euler_rad[k].copy(),
        record.body_rates_rad_s[k].copy(),
    )
