"""Work counters: what one task activation did, counted by the code that did it.

Each counter is a plain count (no time): a QP solve's sizes and iterations, or how many times
each fixed-cost piece of a controller ran. cost_model.cost_us turns counts into the time a
flight computer (targets.py) takes for them. Frozen and small: one is made per solve or step.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

OSQP = "osqp"
DAQP = "daqp"
QP_SOLVERS = (OSQP, DAQP)
"""The QP solvers whose work the cost model knows (a target file has one table per solver)."""


@dataclass(frozen=True, slots=True)
class QpWork:
    """One QP solve as the solver did it.

    solver: which solver (QP_SOLVERS); variables n and constraints m of the QP; the nonzeros
    of the upper triangle of its Hessian P and of its constraint matrix A; iterations the solve
    took (DAQP: its active-set changes); factorisations: numeric (re)factorisations of the KKT
    matrix during the solve (OSQP: its rho updates; DAQP: none; the first factorisation belongs
    to setup, done before the flight). DAQP works on the dense QP: its nonzeros are those of
    its dense factors, n(n+1)/2 and m n (controller/daqp_qp.py). active_start, active_end:
    DAQP's working set (its active constraints) when the solve starts (the last solve's, a
    warm start) and when it ends (the solution's nonzero multipliers); OSQP: 0. An
    active-set change costs with the working set's size (cost_model.DAQP_TERMS).
    """

    solver: str
    variables: int
    constraints: int
    hessian_nonzeros: int
    constraint_nonzeros: int
    iterations: int
    factorisations: int = 0
    active_start: int = 0
    active_end: int = 0

    def of_solve(
        self, iterations: int, factorisations: int = 0, active: tuple[int, int] = (0, 0)
    ) -> QpWork:
        """This QP's sizes with one solve's iterations, factorisations and working-set sizes
        (at its start and end; DAQP's)."""
        return replace(
            self,
            iterations=iterations,
            factorisations=factorisations,
            active_start=active[0],
            active_end=active[1],
        )


@dataclass(frozen=True, slots=True)
class KernelWork:
    """How many times each fixed-cost piece of a controller step ran (a count per field).

    position_pid: the position loop without its fuzzy look-ups (errors, |e|, a 3-axis PID with
    anti-windup, the acceleration feed-forward); fuzzy_lookups: interpolations in the fuzzy
    table (one per axis, one more for alpha); thrust_attitude: desired acceleration to thrust
    and attitude, with the attitude feed-forward from the reference; attitude_loop: the attitude
    PD to torques (Euler rates included); mixer: U1..U4 to rotor thrusts when they fit;
    mixer_saturations: the mixer calls that had to saturate (their extra work, on top of
    `mixer`: controller/mixer.py's Mixer.last_saturated says which);
    observer_update: the offset-free MPC's disturbance observer step and its target;
    mpc_prepare: the MPC's state vector and the fixed part of building its reference;
    reference_rows: reference rows built for the MPC (Np + 1 per solve);
    gradient_multiply_adds: multiply-adds of the QP's linear cost q from the state, the last
    input, the reference (and the disturbance); trigger_blend: the event trigger's check and the
    parallel controller's blend.
    """

    position_pid: int = 0
    fuzzy_lookups: int = 0
    thrust_attitude: int = 0
    attitude_loop: int = 0
    mixer: int = 0
    mixer_saturations: int = 0
    observer_update: int = 0
    mpc_prepare: int = 0
    reference_rows: int = 0
    gradient_multiply_adds: int = 0
    trigger_blend: int = 0

    def __add__(self, other: KernelWork) -> KernelWork:
        return KernelWork(*(a + b for a, b in zip(self.counts(), other.counts(), strict=True)))

    def counts(self) -> tuple[int, ...]:
        """The counts in KERNEL_NAMES order."""
        return tuple(getattr(self, name) for name in KERNEL_NAMES)


KERNEL_NAMES = tuple(f.name for f in fields(KernelWork))
"""The fixed-cost pieces, in order: the keys of a target file's [kernels] table."""
NO_KERNELS = KernelWork()


@dataclass(frozen=True, slots=True)
class StepWork:
    """One controller step's work: its fixed-cost pieces and the QP it solved (None: none)."""

    kernels: KernelWork = NO_KERNELS
    qp: QpWork | None = None
