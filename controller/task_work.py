"""What a task counts of its work on a flight computer (timing/activation_cost.py's
WORK_COUNTERS): the position loop, the attitude loop, the motors, an MPC solve."""

from __future__ import annotations

from quadcosim.controller.mpc import LinearMpc, MpcPlan
from quadcosim.timing.activation_cost import ActivationCost, Counters
from quadcosim.timing.programs import iterations_within

AXES = 3
MOTOR_COUNTERS = {"mixer": 1, "output": 1}
"""What writing a command to the motors costs: the mixer and the write."""


def position_counters(fuzzy: bool, fusion_weight: bool) -> dict[str, float]:
    """The position loop of one step: sample, PID on three axes, the fuzzy look-ups (one per
    axis, one more for the parallel controller's alpha), the thrust and attitude inversion."""
    lookups = (AXES + (1 if fusion_weight else 0)) if fuzzy else 0
    return {"sample": 1, "pid_axis": AXES, "fuzzy_lookup": lookups, "inversion": 1}


ATTITUDE_COUNTERS = {"sample": 1, "attitude_axis": AXES}
"""The attitude PD of one step: sample the attitude and rates, three axes."""


class SolverWork:
    """What one MPC solve counts: the reference and linear cost (dense multiply-accumulates),
    the solve, each iteration's KKT solve and vector updates, each refactorisation."""

    def __init__(self, mpc: LinearMpc, observer_macs: int = 0) -> None:
        variables, constraints, nonzeros = mpc.qp_size
        self.nonzeros, self.vector = nonzeros, variables + constraints
        self.dense_macs = mpc.gradient_macs + (mpc.horizon + 1) * mpc.n_states + observer_macs

    def counters(self, iterations: int, factorizations: int = 0) -> dict[str, float]:
        return {
            "sample": 1,
            "dense_mac": self.dense_macs,
            "qp_solve": 1,
            "qp_iteration": iterations,
            "qp_iteration_nonzeros": iterations * self.nonzeros,
            "qp_iteration_vector": iterations * self.vector,
            "qp_factorization": factorizations,
        }

    def plan_counters(self, plan: MpcPlan) -> dict[str, float]:
        return self.counters(plan.iterations, plan.rho_updates)

    def cap(self, budget_us: float | None, cost: ActivationCost) -> int | None:
        """The iteration cap that fits budget_us [µs] (None: no budget, no cap)."""
        if budget_us is None:
            return None
        return iterations_within(
            budget_us, lambda i: merged(self.counters(i), MOTOR_COUNTERS), cost
        )


def merged(*parts: Counters) -> dict[str, float]:
    """Counters added up key by key."""
    total: dict[str, float] = {}
    for part in parts:
        for key, value in part.items():
            total[key] = total.get(key, 0) + value
    return total
