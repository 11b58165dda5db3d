"""What the executive asks of a controller's task program, and what one activation gives back.

A task program (controller/task_programs.py builds one per controller) declares its tasks
(tasks.TaskDecl, data-flow order) and runs any of them on a `Sample`: the state sampled at the
activation's release and the reference of its control step. An activation reads what the
other tasks had published when it starts and publishes its own result only when it completes
(`publish`): the executive calls `run` when the scheduler first gives the activation the core
and `publish` at its modelled completion, so a slow task's result reaches the others, and the
plant, when it would on the flight computer. `run` returns the work the activation did
(work.StepWork), from which the target's cost model gives its time.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple, Protocol

import numpy as np

from quadcosim.contract import Command, ReferencePreview, VehicleState
from quadcosim.timing.activation_cost import ActivationCost
from quadcosim.timing.tasks import TaskDecl
from quadcosim.timing.work import StepWork


class Sample(NamedTuple):
    """What an activation reads of the world: control step `step` at t_s [s], the vehicle
    state sampled at its release, the reference preview of that step."""

    step: int
    t_s: float
    state: VehicleState
    reference: ReferencePreview


class Activation(NamedTuple):
    """What one activation did: its work (work.StepWork); for a task that writes the motors,
    the command and its rotor thrusts f1..f4 [N] (None: it wrote nothing, the motors hold);
    requests: tasks it releases at its completion (sporadic ones); solved: it solved a QP,
    solve_ms OSQP's time for it on this machine [ms]."""

    work: StepWork
    command: Command | None = None
    rotor_thrusts_n: np.ndarray | None = None
    requests: tuple[str, ...] = ()
    solved: bool = False
    solve_ms: float = 0.0


class TaskProgram(Protocol):
    """A controller's tasks, as the executive runs them (module doc)."""

    tasks: tuple[TaskDecl, ...]

    def reset(self) -> None:
        """Forget everything (the controller reset, nothing published)."""

    def run(
        self, task: str, sample: Sample, budget_us: float | None, cost: ActivationCost
    ) -> Activation:
        """Run one activation of `task` on `sample`. budget_us: under the `cap` policy, the
        time the activation may take [µs] (a solver task caps its iterations to fit, by
        `cost`); None: no cap."""

    def publish(self, task: str) -> None:
        """The last activation of `task` completed: its result is now what others read."""


def iterations_within(
    budget_us: float, work_for: Callable[[int], StepWork], cost: ActivationCost
) -> int | None:
    """The most solver iterations (>= 1) whose activation cost fits budget_us, for a cost
    affine in the iterations (work_for(i): the work of an activation of i iterations); None
    when iterations cost nothing (no cap needed)."""
    fixed = cost(work_for(0))
    per_iteration = cost(work_for(1)) - fixed
    if not per_iteration > 0.0:
        return None
    return max(1, math.floor((budget_us - fixed) / per_iteration))
