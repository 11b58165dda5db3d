"""What each task of a controller does of its work on a flight computer, in the cost model's
counters (timing/work.py): the position loop, the attitude loop and the motors, an MPC solve."""

from __future__ import annotations

import numpy as np

from quadcosim.controller.mpc import LinearMpc, MpcPlan
from quadcosim.timing.activation_cost import ActivationCost
from quadcosim.timing.programs import iterations_within
from quadcosim.timing.work import NO_KERNELS, OSQP, KernelWork, QpWork, StepWork

AXES = 3
NOTHING = StepWork()
"""An activation that found nothing to do."""
MOTORS = KernelWork(mixer=1)
"""What writing a command to the motors costs: the mixer."""
ATTITUDE = KernelWork(attitude_loop=1) + MOTORS
"""The attitude task: the attitude PD (Euler rates included), then the mixer."""
BLEND = KernelWork(trigger_blend=1)
"""The parallel controller's blend (the trigger's check with it)."""
OBSERVER = KernelWork(observer_update=1, mixer=1)
"""The offset-free MPC's observer step: its update and target, and the mixer its `applied`
passes the step's input through."""


def position_work(fuzzy: bool, fusion_weight: bool) -> StepWork:
    """The position task of one step: the position PID, its fuzzy look-ups (one per axis, one
    more for the parallel controller's alpha), the thrust and attitude inversion."""
    lookups = (AXES + int(fusion_weight)) if fuzzy else 0
    return StepWork(KernelWork(position_pid=1, fuzzy_lookups=lookups, thrust_attitude=1))


class SolverWork:
    """What one MPC solve does: the state vector and reference rows, the linear cost q
    (multiply-adds), and the QP solve itself (sizes, iterations, refactorisations)."""

    def __init__(self, mpc: LinearMpc, extra: KernelWork = NO_KERNELS) -> None:
        hessian, constraint = mpc.hessian, mpc.constraint
        variables = hessian.shape[0]
        parameters = mpc.n_states + mpc.n_inputs + mpc.horizon * mpc.n_states
        if mpc.model.disturbance is not None:
            parameters += mpc.model.disturbance.shape[1]
        self.kernels = extra + KernelWork(
            mpc_prepare=1,
            reference_rows=mpc.horizon + 1,
            gradient_multiply_adds=variables * parameters,
        )
        self.size = QpWork(
            OSQP,
            variables,
            constraint.shape[0],
            int(np.count_nonzero(np.triu(hessian))),
            int(np.count_nonzero(constraint)),
            0,
        )
        """The QP's sizes, as OSQP is set up with them (no iterations)."""

    def work(self, iterations: int, factorisations: int = 0) -> StepWork:
        """A solve of `iterations` iterations and `factorisations` refactorisations."""
        size = self.size
        qp = QpWork(
            OSQP,
            size.variables,
            size.constraints,
            size.hessian_nonzeros,
            size.constraint_nonzeros,
            iterations,
            factorisations,
        )
        return StepWork(self.kernels, qp)

    def plan_work(self, plan: MpcPlan) -> StepWork:
        """The work of a solve that gave `plan` (its own QpWork where the MPC counts one)."""
        counted = getattr(plan, "work", None)
        if counted is not None:
            return StepWork(self.kernels, counted)
        return self.work(plan.iterations)

    def cap(
        self, budget_us: float | None, cost: ActivationCost, with_it: KernelWork = MOTORS
    ) -> int | None:
        """The iteration cap that fits budget_us [µs], the task's other work `with_it` too
        (None: no budget, no cap)."""
        if budget_us is None:
            return None

        def work(iterations: int) -> StepWork:
            solve = self.work(iterations)
            return StepWork(solve.kernels + with_it, solve.qp)

        return iterations_within(budget_us, work, cost)


def plus(work: StepWork, kernels: KernelWork) -> StepWork:
    """`work` with `kernels` more."""
    return StepWork(work.kernels + kernels, work.qp)
