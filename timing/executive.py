"""The executive: a controller's tasks run on one modelled core, period by period, each
command reaching the plant at the first grid point at or after its modelled completion.

Per control period k (`period`): the clock releases the tasks due at t_k, each reading the
state sampled then (a task whose last activation is unfinished skips the release unless its
policy is `late`); the core runs them by fixed priority up to t_k+1 (scheduler.Core). When an
activation first gets the core the task program runs it (what it computes depends on what the
others had published by then) and the target's cost model turns its work counters into its
execution time; when it completes its result is published, and a motor command is queued for
grid point ceil(t_finish / h). The period's output lists where on the grid the rotor thrusts
change within [t_k, t_k+1) and which command is in effect at its end, with that command's
response time (from its state's sample to its taking effect). `report` is result.json's timing
block (task_stats.py); `timeline` what the figures draw.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from time import perf_counter_ns
from typing import Any

import numpy as np

from quadcosim.contract import ActuatorOutput, Command, TimedOutput, VehicleState
from quadcosim.timing.activation_cost import ActivationCost, cost_ns
from quadcosim.timing.deployment import Deployment, to_ns
from quadcosim.timing.programs import Sample, TaskProgram
from quadcosim.timing.scheduler import Core, Job, Segment
from quadcosim.timing.table_rows import TableRows
from quadcosim.timing.task_stats import (
    TaskCounts,
    demand_warning,
    miss_warnings,
    task_document,
    times_ms,
)
from quadcosim.timing.tasks import CAP, LATE, Task, rate_monotonic
from quadcosim.units import NS_PER_MS, NS_PER_S, NS_PER_US


@dataclass(frozen=True)
class Timeline:
    """What the timing figures draw: every execution segment (task, release, start, end
    [ns]), every job (task, release, deadline, start, finish [ns, None: not reached],
    preemptions), every skipped release (task, release [ns]), the tasks in priority order, and
    the instants [ns] at which an MPC solve completed. A compiled flight's segments and jobs are
    TableRows (made into tuples when first read), equal to the tuples the executive makes."""

    tasks: tuple[str, ...]
    segments: Sequence[Segment]
    jobs: Sequence[tuple[str, int, int, int | None, int | None, int]]
    skips: tuple[tuple[str, int], ...]
    solves_ns: tuple[int, ...]
    control_period_ns: int


class Executive:
    """A task program on a modelled core (module doc).

    cost: the target's cost function (activation_cost); initial: the output in effect before
    the first command (the motors at the nominal hover thrust)."""

    def __init__(
        self,
        program: TaskProgram,
        cost: ActivationCost,
        computer: Deployment,
        control_period_s: float,
        initial: ActuatorOutput,
    ) -> None:
        self.program, self.cost, self.computer = program, cost, computer
        self.control_period_ns = to_ns(control_period_s)
        self.grid_ns = to_ns(computer.grid_s)
        if self.control_period_ns % self.grid_ns:
            raise ValueError(
                f"the grid {computer.grid_s:g} s must divide the control period "
                f"{control_period_s:g} s"
            )
        self.grid_steps = self.control_period_ns // self.grid_ns
        self.tasks: tuple[Task, ...] = rate_monotonic(
            program.tasks, self.control_period_ns, computer.overrun, computer.attitude_period_ns()
        )
        self._by_name = {task.name: task for task in self.tasks}
        self._clocked = tuple(task for task in self.tasks if not task.decl.sporadic)
        instants = sorted(
            {
                offset_ns // self.grid_ns
                for task in self._clocked
                for offset_ns in range(0, self.control_period_ns, task.period_ns)
            }
        )
        """The grid offsets within a period at which some task may be released: 0, and the
        fast attitude task's releases."""
        self._next_instant = dict(zip(instants, [*instants[1:], self.grid_steps], strict=True))
        self._phases = math.lcm(
            *(
                task.period_ns // math.gcd(task.period_ns, self.control_period_ns)
                for task in self._clocked
            )
        )
        """Control periods after which the clocked releases repeat."""
        self._due = [
            {
                offset: tuple(
                    task
                    for task in self._clocked
                    if (phase * self.control_period_ns + offset * self.grid_ns) % task.period_ns
                    == 0
                )
                for offset in instants
            }
            for phase in range(self._phases)
        ]
        """The clocked tasks released at each phase (k mod _phases) and grid offset, in
        priority order: the releases, computed once."""
        self._capped = {task.name: task.policy == CAP and task.decl.solver for task in self.tasks}
        self._capping = any(self._capped.values())
        """A solver's budget reads the queue (_budget_us): no chain without it (Core.run_chain)."""
        self.initial = initial
        self.core = Core()
        self.reset()

    def reset(self) -> None:
        self.program.reset()
        self.core.reset()
        self.counts = {task.name: TaskCounts(task) for task in self.tasks}
        self._writes: deque[tuple[int, np.ndarray, Command, int]] = deque()
        """Commands to take effect: (grid index, rotor thrusts, command, response [ns])."""
        self._in_effect = (self.initial.rotor_thrusts_n, self.initial.command, -1)
        self._jobs: list[Job] = []
        self._job_rows: TableRows | None = None
        self._segment_rows: TableRows | None = None
        """The jobs and segments of a flight the executive adopted (adopt), else None: those of
        self._jobs and self.core."""
        self._skips: list[tuple[str, int]] = []
        self._solves_ns: list[int] = []
        self._command_response_ns: list[int] | np.ndarray = []
        self._desktop_ns, self._solve_ms, self._solved = 0, 0.0, False
        self._period: Sample | None = None

    # ---- one control period ---------------------------------------------------------------
    def period(self, sample: Sample) -> TimedOutput:
        """Release the tasks due at control step sample.step, run the core to the next
        release instant (the next step, or a fast attitude task's next release within the
        period: TimedOutput.sample_at, then `resume`), and say how the rotor thrusts change on
        the grid up to it (module doc). Periods skipped since the last (their states never
        came: real time on a busy machine) release nothing; the core runs on through them, and
        what they wrote comes first in the changes, at negative offsets."""
        self._desktop_ns, self._solve_ms, self._solved = 0, 0.0, False
        self._period = sample
        start_ns = sample.step * self.control_period_ns
        if self.core.now_ns < start_ns:  # periods whose states never came (real time over
            self.core.run_until(start_ns, self._start, self._finish)  # UDP): no releases
        return self._slice(0, sample)

    def resume(self, offset: int, state: VehicleState) -> TimedOutput:
        """Go on with the period at grid offset `offset` (the last TimedOutput's sample_at),
        the state sampled there."""
        first = self._period
        sample = Sample(
            first.step, first.t_s + offset * self.grid_ns / NS_PER_S, state, first.reference
        )
        return self._slice(offset, sample)

    def _slice(self, offset: int, sample: Sample) -> TimedOutput:
        """Release what is due at grid offset `offset` of the period, run the core to the next
        release instant, and the rotor thrusts' changes up to it."""
        k = sample.step
        first = k * self.grid_steps
        at_ns = (first + offset) * self.grid_ns
        stop = self._next_instant[offset]
        end = first + stop
        due = self._due[k % self._phases][offset]
        core = self.core
        if core.busy or self._capping:
            for task in due:
                self._release(task, at_ns, sample)
            core.run_until(end * self.grid_ns, self._start, self._finish)
        else:  # nothing queued and none can skip: the periodic chain as it comes
            jobs = [self._job(task, at_ns, sample) for task in due]
            core.run_chain(jobs, end * self.grid_ns, self._start, self._finish)
        writes = self._writes
        if writes and writes[0][0] <= first + offset:
            changes = []
        else:  # the thrusts held from before
            changes = [(offset, self._in_effect[0])]
        while writes and writes[0][0] < end:
            grid_index, thrusts, command, response_ns = writes.popleft()
            changes.append((grid_index - first, thrusts))
            self._in_effect = (thrusts, command, response_ns)
            self._command_response_ns.append(response_ns)
        thrusts, held, response_ns = self._in_effect
        command = held
        if held.mpc_triggered != self._solved or held.mpc_solve_ms != self._solve_ms:
            command = Command(
                held.thrust_torque, held.alpha, self._solved, self._solve_ms, held.gains
            )
        applied = ActuatorOutput(thrusts, command, self._desktop_ns / NS_PER_MS)
        response_ms = math.nan if response_ns < 0 else response_ns / NS_PER_MS
        return TimedOutput(tuple(changes), applied, response_ms, stop)

    def _release(self, task: Task, at_ns: int, sample: Sample) -> None:
        counts = self.counts[task.name]
        if counts.released != counts.completed and task.policy != LATE:  # still open
            counts.skipped += 1
            self._skips.append((task.name, at_ns))
            return
        self.core.release(self._job(task, at_ns, sample))

    def _job(self, task: Task, at_ns: int, sample: Sample) -> Job:
        """A released activation of `task`, counted (Core.release or run_chain runs it)."""
        job = Job(task, at_ns, at_ns + task.deadline_ns, sample)
        self.counts[task.name].released += 1
        self._jobs.append(job)
        return job

    def _start(self, job: Job) -> int:
        name = job.task.name
        budget_us = self._budget_us(job) if self._capping and self._capped[name] else None
        wall_start = perf_counter_ns()
        activation = self.program.run(name, job.sample, budget_us, self.cost)
        self._desktop_ns += perf_counter_ns() - wall_start
        job.result = activation
        counts = self.counts[name]
        work = activation.work
        if work is counts.last_work:  # a task's fixed work comes back as the same object
            cost = counts.last_cost_ns
        else:
            cost = counts.last_cost_ns = cost_ns(self.cost, work)
            counts.last_work = work
        counts.busy_ns += cost
        counts.cost_ns.append(cost)
        return cost

    def _finish(self, job: Job) -> None:
        name = job.task.name
        counts = self.counts[name]
        counts.completed += 1
        counts.preemptions += job.preemptions
        finish_ns = job.finish_ns
        counts.response_ns.append(finish_ns - job.release_ns)
        if finish_ns > job.deadline_ns:
            counts.late += 1
        self.program.publish(name)
        activation = job.result
        if activation.solved:
            self._solved = True
            self._solve_ms += activation.solve_ms
            self._solves_ns.append(finish_ns)
        thrusts = activation.rotor_thrusts_n
        if thrusts is not None:
            grid_index = -(-finish_ns // self.grid_ns)
            response_ns = grid_index * self.grid_ns - job.release_ns  # its state's sample
            self._writes.append((grid_index, thrusts, activation.command, response_ns))
        for requested in activation.requests:
            self._release(self._by_name[requested], finish_ns, job.sample)
        job.sample = job.result = None  # the timeline keeps the job's times, not its state

    def _budget_us(self, job: Job) -> float:
        """What a solver activation may take [µs] to meet its deadline: the time to it, less
        the higher-priority releases before it and the rest of its own chain (each at its
        last cost)."""
        start, deadline, priority = job.start_ns, job.deadline_ns, job.task.priority
        demand = 0
        for task in self._clocked:
            if task.priority < priority:
                releases = (deadline - 1) // task.period_ns - start // task.period_ns
                demand += max(releases, 0) * self.counts[task.name].last_cost_ns
        for other in self.core.unfinished():
            if other.task.priority > priority and other.release_ns == job.release_ns:
                demand += self.counts[other.task.name].last_cost_ns
        return (deadline - start - demand) / NS_PER_US

    def adopt(
        self,
        jobs: np.ndarray,
        segments: np.ndarray,
        skips: np.ndarray,
        solves_ns: np.ndarray,
        responses_ns: np.ndarray,
        start_costs_ns: np.ndarray,
        now_ns: int,
    ) -> None:
        """Take the tallies of a flight the compiled step flew with this executive's tasks
        (scenarios/flight/compiled_timed.py), so report() and timeline() say what they would
        had the executive flown it: the job table (rows: the task's index in priority order,
        release, deadline, start, finish, preemptions, cost [ns; -1: not reached]), the
        segments (task index, release, start, end [ns]), the skipped releases (task index, at
        [ns]), the solves' completions [ns], the applied commands' response times [ns] in the
        order they took effect, each job's (task index, cost [ns]) in the order the jobs
        started, and the core's time."""
        tasks = self.tasks
        names = [task.name for task in tasks]
        self._jobs = []
        self._job_rows = TableRows(
            (jobs[:, 0], *(jobs[:, i] for i in (1, 2, 3, 4, 5))), names, nullable=(3, 4)
        )
        unfinished = []
        for task_index, release, deadline, start, _, preemptions, cost in jobs[
            jobs[:, 4] < 0
        ].tolist():
            job = Job(tasks[task_index], release, deadline, preemptions=preemptions)
            if start >= 0:
                job.start_ns, job.cost_ns = start, cost
            unfinished.append(job)
        task_of, finish, deadline = jobs[:, 0], jobs[:, 4], jobs[:, 2]
        done, late = finish >= 0, finish > deadline
        released = np.bincount(task_of, minlength=len(tasks))
        skipped = np.bincount(skips[:, 0], minlength=len(tasks))
        self.counts = {}
        for index, task in enumerate(tasks):
            counts = self.counts[task.name] = TaskCounts(task)
            mine = done & (task_of == index)
            cost = start_costs_ns[start_costs_ns[:, 0] == index, 1]
            counts.released, counts.skipped = int(released[index]), int(skipped[index])
            counts.completed = int(np.count_nonzero(mine))
            counts.late = int(np.count_nonzero(mine & late))
            counts.preemptions = int(jobs[mine, 5].sum())
            counts.cost_ns, counts.busy_ns = cost, int(cost.sum())  # arrays: task_stats reads
            counts.response_ns = finish[mine] - jobs[mine, 1]  # them as they are
        self._skips = [(tasks[index].name, at) for index, at in skips.tolist()]
        self._solves_ns = solves_ns.tolist()
        self._command_response_ns = responses_ns.copy()
        self._segment_rows = TableRows(tuple(segments.T), names)
        self.core.adopt(now_ns, [], unfinished)

    # ---- what the flight reports ----------------------------------------------------------
    def report(self, steps: int) -> dict[str, Any]:
        """result.json's timing block after `steps` control periods (docs/scheduling.md)."""
        end_ns = steps * self.control_period_ns
        unfinished: dict[str, list[Job]] = {name: [] for name in self._by_name}
        for job in self.core.unfinished():
            unfinished[job.task.name].append(job)
        tasks = {
            name: task_document(counts, unfinished[name], end_ns, end_ns)
            for name, counts in self.counts.items()
        }
        demand = sum(
            block["demand"] for block in tasks.values() if block["demand"] == block["demand"]
        )
        busy = sum(counts.busy_ns for counts in self.counts.values())
        return {
            "flight_computer": self.computer.target,
            "grid_s": self.grid_ns / 1e9,
            "mpc": self.computer.mpc,
            "overrun": self.computer.overrun,
            "utilisation": busy / end_ns if end_ns else math.nan,
            "demand": demand,
            "command_response_ms": times_ms(self._command_response_ns),
            "commands": len(self._command_response_ns),
            "tasks": tasks,
            "warnings": miss_warnings(tasks) + demand_warning(demand),
        }

    def timeline(self) -> Timeline:
        """Everything the core did this flight, for the figures."""
        return Timeline(
            tasks=tuple(task.name for task in self.tasks),
            segments=tuple(self.core.segments)
            if self._segment_rows is None
            else self._segment_rows,
            jobs=tuple(
                (j.task.name, j.release_ns, j.deadline_ns, j.start_ns, j.finish_ns, j.preemptions)
                for j in self._jobs
            )
            if self._job_rows is None
            else self._job_rows,
            skips=tuple(self._skips),
            solves_ns=tuple(self._solves_ns),
            control_period_ns=self.control_period_ns,
        )


def hover_output(thrust_n: float) -> ActuatorOutput:
    """The motors before the first command: each rotor at a quarter of the hover thrust
    thrust_n [N] (the controller's nominal m g), no diagnostics."""
    quarter = thrust_n / 4.0
    return ActuatorOutput(np.full(4, quarter), Command(np.array([thrust_n, 0.0, 0.0, 0.0])), 0.0)
