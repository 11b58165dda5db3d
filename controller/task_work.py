"""What each task of a controller does of its work on a flight computer, in the cost model's
counters (timing/work.py), from the pieces the controllers count themselves: the position loop,
the attitude loop, the mixer (more when it saturates), the offset-free observer, an MPC solve
(LinearMpc.plan_kernels, MpcPlan.work).

A task's work is one of a few objects made once (`TaskWork.of`), so the executive prices each
once: an activation returns the same object whenever it did the same work.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from quadcosim.controller.mixer import Mixer
from quadcosim.timing.activation_cost import ActivationCost
from quadcosim.timing.programs import iterations_within
from quadcosim.timing.work import DAQP, NO_KERNELS, KernelWork, QpWork, StepWork

if TYPE_CHECKING:  # OSQP (and scipy.sparse) load only for a controller that has an MPC
    from quadcosim.controller.mpc import LinearMpc, MpcPlan

AXES = 3
NOTHING = StepWork()
"""An activation that found nothing to do."""
MIXER = (KernelWork(mixer=1), KernelWork(mixer=1, mixer_saturations=1))
"""The mixer's work, when the command fits the rotors and when it saturates them."""
ATTITUDE = KernelWork(attitude_loop=1)
"""The attitude PD (Euler rates included)."""
BLEND = KernelWork(trigger_blend=1)
"""The parallel controller's blend (the trigger's check with it)."""


def position_work(fuzzy: bool, fusion_weight: bool) -> StepWork:
    """The position task of one step: the position PID, its fuzzy look-ups (one per axis, one
    more for the parallel controller's alpha), the thrust and attitude inversion."""
    lookups = (AXES + int(fusion_weight)) if fuzzy else 0
    return StepWork(KernelWork(position_pid=1, fuzzy_lookups=lookups, thrust_attitude=1))


class TaskWork:
    """The work of a task that writes the motors: `base`, the mixer (its saturation told by
    the task's mixer) and, with `observer` (an MPC channel's step_kernels, by its mixer's
    saturation: the offset-free observer), the channel's per-step work."""

    def __init__(self, base: KernelWork, observer: tuple[KernelWork, KernelWork] | None) -> None:
        observed = observer or (NO_KERNELS, NO_KERNELS)
        self._works = {
            (mixed, seen): StepWork(base + MIXER[mixed] + observed[seen])
            for mixed in (False, True)
            for seen in (False, True)
        }

    def of(self, mixer: Mixer, channel_saturated: bool = False) -> StepWork:
        """This activation's work: the last mixer call's and the channel's saturation."""
        return self._works[mixer.last_saturated, channel_saturated]

    def work(self, mixer_saturated: bool, channel_saturated: bool = False) -> StepWork:
        """The work of an activation whose mixer did (not) saturate, and its channel's."""
        return self._works[mixer_saturated, channel_saturated]


class SolverWork:
    """What one MPC solve does: its plan's fixed work (state vector, reference rows, the linear
    cost) and the QP solve itself (sizes, iterations, refactorisations), plus `extra`."""

    def __init__(self, mpc: LinearMpc, extra: KernelWork = NO_KERNELS) -> None:
        self.kernels = mpc.plan_kernels + extra
        self._mpc = mpc
        self._solves: dict[tuple, StepWork] = {}

    @property
    def size(self) -> QpWork:
        """The QP's sizes, as the solver is set up with them now (no iterations)."""
        return self._mpc.qp_size

    def work(self, iterations: int, factorisations: int = 0) -> StepWork:
        """A solve of `iterations` iterations and `factorisations` refactorisations (what the
        cap policy prices before the solve: a DAQP working set at its largest, min(n, m), so
        a capped solve fits its budget whatever its working set)."""
        size = self.size
        full = min(size.variables, size.constraints) if size.solver == DAQP else 0
        return StepWork(self.kernels, size.of_solve(iterations, factorisations, (full, full)))

    def plan_work(self, plan: MpcPlan, with_it: KernelWork = NO_KERNELS) -> StepWork:
        """The work of the solve that gave `plan` (MpcPlan.work, as the MPC counted it), the
        task's other work `with_it` too; one object per distinct work."""
        key = (plan.work, with_it)
        work = self._solves.get(key)
        if work is None:
            work = self._solves[key] = StepWork(self.kernels + with_it, plan.work)
        return work

    def cap(
        self, budget_us: float | None, cost: ActivationCost, with_it: KernelWork = NO_KERNELS
    ) -> int | None:
        """The iteration cap that fits budget_us [µs], the task's other work `with_it` too
        (None: no budget, no cap)."""
        if budget_us is None:
            return None

        def work(iterations: int) -> StepWork:
            solve = self.work(iterations)
            return StepWork(solve.kernels + with_it, solve.qp)

        return iterations_within(budget_us, work, cost)
