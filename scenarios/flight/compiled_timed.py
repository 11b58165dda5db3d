"""Flying a flight's steps compiled on a modelled flight computer (c/timed_step.c): the
executive's releases, the fixed-priority core, each command at the first grid point at or
after its completion and the plant on the grid, in chunks of control steps per ctypes call,
as the executive (timing/executive.py) flies them in Python, which stays the reference.

The cost model stays Python's, a pure function of the work counters: each task's fixed work is
priced once before the flight, and each MPC solve's work (its iterations, as OSQP counted them)
when Python has solved it; the C sees costs in whole nanoseconds. Where the parallel
controller's trigger fires (every MPC task of mpc and cascade) the chunk stops at the MPC
task's start, Python solves with OSQP as the task program does, and the next call goes on
from there. At the end the
executive adopts the C's tallies (Executive.adopt), so the timing report and the timeline are
the executive's own.

It applies to pid, parallel, mpc and cascade (the paper's MPC channel, not the offset-free
ones) in process on any flight computer, with the MPC inline or async (the parallel
controller's a sporadic task its position task releases), a fast attitude task or not (at its
releases within the period the C samples the plant's state there, as Executive.resume is given
it) and every overrun policy (under `cap` a solver task's budget computed in C as the executive
does, its iteration cap in Python; under `late` a release behind an open job waits in its
task's queue); elsewhere (the offset-free controllers) compiled_timed_flight returns None and
the executive flies every period in Python (docs/scheduling.md, "The compiled step").
"""

from __future__ import annotations

import ctypes
import math
from typing import TYPE_CHECKING

import numpy as np

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.controller.compiled_mpc_twins import CompiledMpc, compiled_mpc
from quadcosim.controller.compiled_stepper import compiled_controller
from quadcosim.controller.compiled_twins import CompiledPid
from quadcosim.controller.mpc_task_programs import CascadeProgram, ParallelProgram
from quadcosim.controller.position_loop import tracking_error_m
from quadcosim.controller.task_programs import MpcProgram, PidProgram
from quadcosim.controller.task_work import NOTHING
from quadcosim.fmu.plant import Plant
from quadcosim.registry import COMPILED_STEP
from quadcosim.scenarios.flight.compiled_flight import CHUNK_STEPS, CompiledFlight, wind_table
from quadcosim.scenarios.flight.compiled_library import load_library
from quadcosim.scenarios.flight.compiled_timed_types import (
    COMMAND_VALUES,
    JOB_COLUMNS,
    MAX_TASKS,
    SEGMENT_FIELDS,
    SKIP_FIELDS,
    TASK_ATTITUDE,
    TASK_MPC,
    TASK_POSITION,
    WAITING_FIELDS,
    Timed,
)
from quadcosim.scenarios.flight.compiled_types import (
    STOP_DIVERGED,
    STOP_DONE,
    STOP_PYTHON,
    STOP_SOLVE,
)
from quadcosim.scenarios.flight.flight_record import FlightRecord
from quadcosim.scenarios.flight.timed_inproc import TimedInProcessTransport
from quadcosim.scenarios.spec.wind import WindModel
from quadcosim.timing.activation_cost import cost_ns
from quadcosim.timing.executive import Executive
from quadcosim.timing.programs import Sample
from quadcosim.timing.tasks import CAP, LATE
from quadcosim.units import NS_PER_US

if TYPE_CHECKING:  # OSQP loads only for a controller that has an MPC
    from quadcosim.controller.mpc import MpcPlan

KINDS = {"position": TASK_POSITION, "mpc": TASK_MPC, "attitude": TASK_ATTITUDE}
"""The tasks the compiled task programs run (timed_tasks.c), by their declared names."""
PROGRAMS = (PidProgram, ParallelProgram, MpcProgram, CascadeProgram)
"""The task programs the compiled step flies (inline; their controllers' compiled twins)."""


class CompiledTimedFlight(CompiledFlight):
    """One flight's compiled chunks on the executive's flight computer: fly(k) as
    CompiledFlight's; `adopt()` hands the tallies to the executive."""

    def __init__(
        self,
        pid: CompiledPid | CompiledMpc,
        plant: Plant,
        table: ReferencePreview,
        wind_n: np.ndarray,
        record: FlightRecord,
        bound_sq_m2: float,
        executive: Executive,
    ) -> None:
        super().__init__(pid, plant, table, wind_n, record, bound_sq_m2, math.nan)
        self.executive = executive
        steps, period_ns = record.steps, executive.control_period_ns
        per_period = [max(1, period_ns // task.period_ns) for task in executive.tasks]
        jobs = sum(per_period) * steps  # releases (or skips) at most, each task its own rate
        slices = max(per_period) * steps  # release instants: where a running job is cut
        self.jobs = np.full((jobs, len(JOB_COLUMNS)), -1, dtype=np.int64)
        self.segments = np.zeros((jobs + slices + 1, SEGMENT_FIELDS), dtype=np.int64)
        self.skips = np.zeros((jobs, SKIP_FIELDS), dtype=np.int64)
        self.solves = np.zeros(jobs, dtype=np.int64)
        self.responses = np.zeros(jobs, dtype=np.int64)
        self.start_costs = np.zeros((jobs, 2), dtype=np.int64)
        late = executive.computer.overrun == LATE
        self.queue_next = np.full(jobs if late else 1, -1, dtype=np.int64)
        self.waiting = np.zeros((jobs if late else 1, WAITING_FIELDS))
        self.w_grid = np.zeros(jobs, dtype=np.int64)  # the commands, one at most a release
        self.w_response = np.zeros(jobs, dtype=np.int64)
        self.w_command = np.zeros((jobs, COMMAND_VALUES))
        self.slice_at = np.zeros(jobs + 1, dtype=np.int64)
        self.slice_thrusts = np.zeros((jobs + 1, 4))
        self.timed = self._timed(executive, self.interface.held_steps)
        self._timed_args = (*self._args, ctypes.byref(self.timed))
        self._fly_timed = pid.library.fly_timed
        self._adopted = False
        self._plans: dict[int, np.ndarray] = {}
        """The cascade's plans the C may read, by the id it knows them by (kept alive here)."""

    def _timed(self, executive: Executive, held_steps: bool) -> Timed:
        """The C's Timed: the task table, each task's fixed work priced, the tallies' arrays,
        the hover command in effect."""
        program, cost = executive.program, executive.cost
        timed = Timed(n_tasks=len(executive.tasks), nothing_ns=cost_ns(cost, NOTHING))
        for index, task in enumerate(executive.tasks):
            timed.kind[index] = kind = KINDS[task.name]
            timed.period_ns[index] = task.period_ns
            if kind == TASK_POSITION:
                fixed = (program.position_work,) * 2
            elif kind == TASK_ATTITUDE:
                fixed = (program.attitude_work.work(False), program.attitude_work.work(True))
            else:
                fixed = (NOTHING, NOTHING)
            timed.cost_ns[index][:] = [cost_ns(cost, work) for work in fixed]
            timed.open[index] = -1
        timed.applied_row = timed.applied_id = -1
        timed.control_period_ns = executive.control_period_ns
        timed.grid_ns, timed.grid_steps = executive.grid_ns, executive.grid_steps
        shortest_ns = min(task.period_ns for task in executive.tasks)
        timed.slice_steps = min(shortest_ns // executive.grid_ns, executive.grid_steps)
        timed.held_steps = int(held_steps)
        timed.cap = int(executive.computer.overrun == CAP)
        timed.late = int(executive.computer.overrun == LATE)
        if isinstance(program, ParallelProgram):
            timed.equilibrium_u[:] = program.controller.mpc.mpc.equilibrium_input.tolist()
            timed.asynchronous = int(program.asynchronous)
        timed.request = timed.mpc_task = -1
        for index, task in enumerate(executive.tasks):
            timed.sporadic[index] = int(task.decl.sporadic)
            if task.name == "mpc":
                timed.mpc_task = index
        timed.last, timed.released_step, timed.solve_task, timed.effect_response = -1, -1, -1, -1
        initial = executive.initial
        effect = [*initial.command.thrust_torque, *initial.rotor_thrusts_n]
        timed.effect[:] = [*effect, initial.command.alpha, *initial.command.gains]
        names = ("jobs", "segments", "skips", "solves", "responses", "start_costs")
        scratch = ("w_grid", "w_response", "w_command", "slice_at", "slice_thrusts")
        for name in (*names, "queue_next", "waiting", *scratch):
            setattr(timed, name, getattr(self, name).ctypes.data)
        # the skips, solves and responses are at most as many as the releases
        timed.jobs_capacity, timed.segments_capacity = len(self.jobs), len(self.segments)
        timed.w_capacity = len(self.w_grid)
        return timed

    def fly(self, start: int) -> int:
        """Fly steps start.. to the chunk's end (CompiledFlight.fly); raises the controller's
        error where its position task raised, the Plant's where the plant refused."""
        flight, pid = self.flight, self.pid
        stop = min(start + CHUNK_STEPS, self.steps)
        before = flight.plant_steps = self.interface.steps_taken()
        flight.completed_steps = start
        self._adopted = False
        pid.load()
        try:
            self.interface.require_open()
            self._fly_timed(*self._timed_args, ctypes.c_int64(start), ctypes.c_int64(stop))
            while flight.stop == STOP_SOLVE:
                self._solve()
                self.interface.require_open()
                k = ctypes.c_int64(flight.completed_steps)
                self._fly_timed(*self._timed_args, k, ctypes.c_int64(stop))
        finally:  # an interrupt after the call still finds the record and the plant as flown
            pid.store()
            self._note_applied()
            self.interface.record_steps(flight.plant_steps - before)
            self.record.completed_steps = flight.completed_steps
        self.diverged = flight.stop == STOP_DIVERGED
        if flight.stop == STOP_PYTHON:
            self._raise_controller_error()
        if flight.stop not in (STOP_DONE, STOP_DIVERGED):
            self.interface.raise_for(flight.failed_function, flight.fmi_status)
        return flight.completed_steps

    def _sample(self, task: int) -> tuple[int, VehicleState]:
        """The control step and the state an open job of `task` was released with."""
        values = np.array(self.timed.sample[task], dtype=np.float64)
        step = int(self.timed.sample_step[task])
        return step, VehicleState(values[0:3], values[3:6], values[6:9], values[9:12])

    def _solve(self) -> None:
        """The MPC task's solve the chunk stopped at, as its task program solves it (the
        parallel: CompiledParallel.solve; the pure MPC: MpcProgram.run itself; the cascade:
        CascadeProgram.run's plan), its work priced by the cost model, handed to the C."""
        timed, program, cost = self.timed, self.executive.program, self.executive.cost
        step, state = self._sample(timed.solve_task)
        t_s, reference = step * self.period_s, self.preview(step)
        budget_us = timed.solve_budget_ns / NS_PER_US if timed.cap else None  # _budget_us's
        if timed.asynchronous:  # ParallelProgram._run_mpc, asynchronous
            self._note_applied()
            mpc = program.controller.mpc
            timed.solve_error_m = tracking_error_m(state, reference)
            in_use = mpc.planned_estimate
            plan = mpc.plan(t_s, state, reference, program.work.cap(budget_us, cost))
            mpc.planned_estimate = in_use
            self._hand_plan(plan)
            timed.solve_cost_ns = cost_ns(cost, program.work.plan_work(plan))
        elif isinstance(program, ParallelProgram):
            cap = program.work.cap(budget_us, cost)
            timed.solve_given_ms = self.pid.solve(t_s, state, reference, cap)
            timed.solve_cost_ns = cost_ns(cost, program.work.plan_work(self.pid.last_plan))
            timed.solve_u[:] = self.pid.first_input.tolist()
        elif isinstance(program, MpcProgram):
            activation = program.run("mpc", Sample(step, t_s, state, reference), budget_us, cost)
            command = activation.command
            values = [*command.thrust_torque, *activation.rotor_thrusts_n]
            timed.solve_command[:] = [*values, command.alpha, *command.gains]
            timed.solve_given_ms = activation.solve_ms
            timed.solve_cost_ns = cost_ns(cost, activation.work)
        else:
            self._note_applied()
            channel = program.controller.channel
            if not program.asynchronous:
                channel.observe(state)
            plan = channel.plan(t_s, state, reference, program.work.cap(budget_us, cost))
            self._hand_plan(plan)
            timed.solve_cost_ns = cost_ns(cost, program.work.plan_work(plan))
        timed.solve_ready = 1

    def _hand_plan(self, plan: MpcPlan) -> None:
        """A plan (the cascade's, the async parallel's) to the C under a new id, kept alive
        here with the plans the C may still read."""
        timed = self.timed
        inputs = np.ascontiguousarray(plan.inputs, dtype=np.float64)
        plan_id = timed.solve_plan_id + 1
        self._plans = {i: p for i, p in self._plans.items() if i >= timed.plan_out_id}
        self._plans[plan_id] = (inputs, plan)
        timed.solve_plan, timed.solve_plan_rows = inputs.ctypes.data, len(inputs)
        timed.solve_plan_id = plan_id
        timed.solve_given_ms = plan.solve_ms

    def _note_applied(self) -> None:
        """The MPC channel told the plan input the attitude task applied last
        (MpcChannel.note_applied: the next plan starts from it), as CascadeProgram and the
        async ParallelProgram tell it; the async parallel's trigger given the plan it adopted
        (the C's EventTrigger.adopt), so that a chunk starts from it (CompiledParallel.load)."""
        timed, controller = self.timed, self.executive.program.controller
        channel = controller.mpc if timed.asynchronous else getattr(controller, "channel", None)
        if timed.applied_row >= 0:
            inputs, _ = self._plans[timed.applied_id]
            channel.note_applied(inputs[timed.applied_row])
            timed.applied_row = -1
        if timed.asynchronous and timed.has_plan_out:
            trigger = controller.trigger
            trigger.plan = self._plans[timed.plan_out_id][1]
            trigger.error_at_solve_m = self.pid.parallel.error_at_solve_m
            trigger.solves += timed.adopted
            timed.adopted = 0

    def _raise_controller_error(self) -> None:
        """The position task raised at its start (a NaN fuzzy input, time not moving on): its
        Python twin, from the same state (nothing changed), raises the same error."""
        if self.timed.full:
            raise RuntimeError("the compiled step's tallies were full (a bug: please report it)")
        task = next(i for i in range(self.timed.n_tasks) if self.timed.open[i] >= 0)
        step, state = self._sample(task)
        self.pid.controller.attitude_setpoint(step * self.period_s, state, self.preview(step))
        raise RuntimeError(f"the compiled position task refused step {step}; Python did not")

    def adopt(self) -> None:
        """The flight's tallies to the executive (Executive.adopt), once after each chunk."""
        if self._adopted:
            return
        timed = self.timed
        self.executive.adopt(
            self.jobs[: timed.n_jobs],
            self.segments[: timed.n_segments],
            self.skips[: timed.n_skips],
            self.solves[: timed.n_solves],
            self.responses[: timed.n_responses],
            self.start_costs[: timed.started],
            int(timed.now_ns),
        )
        self._adopted = True


def compiled_timed_flight(
    implementation: str,
    transport: object,
    plant: Plant,
    table: ReferencePreview,
    wind: WindModel,
    record: FlightRecord,
    bound_sq_m2: float,
) -> CompiledTimedFlight | None:
    """The compiled chunks of this flight on its flight computer, or None where the executive
    flies it in Python (module doc: what applies), or no compiled library on this machine."""
    if implementation != COMPILED_STEP or type(transport) is not TimedInProcessTransport:
        return None
    executive = transport.executive
    program = executive.program
    if type(program) not in PROGRAMS:
        return None
    tasks = executive.tasks
    if len(tasks) > MAX_TASKS or any(task.name not in KINDS for task in tasks):
        return None
    period_ns, grid_ns = executive.control_period_ns, executive.grid_ns
    fast = {t.period_ns for t in tasks if t.period_ns < period_ns}
    if len(fast) > 1 or any(period_ns % p or p % grid_ns for p in fast):
        return None  # release instants other than a fast attitude task's
    if any(t.period_ns % period_ns for t in tasks if t.period_ns >= period_ns):
        return None
    library = load_library()
    if library is None:
        return None
    pid = compiled_controller(library, program.controller, program.mixer) or compiled_mpc(
        library, program.controller, program.mixer
    )
    if pid is None:
        return None
    wind_n = np.ascontiguousarray(wind_table(wind, record.steps, pid.params.control_period_s))
    flight = CompiledTimedFlight(pid, plant, table, wind_n, record, bound_sq_m2, executive)
    transport.compiled = flight
    return flight
