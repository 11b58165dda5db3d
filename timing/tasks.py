"""A flight computer's tasks: what each is (period, priority, deadline, overrun policy), and
the rate-monotonic priorities of a controller's declared task table.

A controller declares its tasks once (controller/task_programs.py), as ArduPilot's
`scheduler_tasks[]` does: a name, a period in control periods, whether it writes the motors,
whether its work has solver iterations a cap can bound, whether another task releases it
(sporadic) rather than the clock. The declaration order is the data-flow order (a producer
before its consumers); `rate_monotonic` turns the table into priorities: the shorter period
first, ties in declaration order, so a chain released at one instant runs producer first.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

SKIP, CAP, LATE = "skip", "cap", "late"
OVERRUN_POLICIES = (SKIP, CAP, LATE)
"""What happens to an activation that would overrun (docs/scheduling.md, "Overrun policies"):
skip: a release while the task's previous activation is unfinished is skipped, the last output
held (ArduPilot's scheduler skips a task that does not fit and counts the slip); cap: the
solver's iterations are capped so the activation fits its deadline, its best iterate used (the
Crazyflie's TinyMPC caps its ADMM iterations); late: every activation runs to completion, the
next one queued behind it."""


@dataclass(frozen=True)
class TaskDecl:
    """One task as a controller declares it.

    name: unique in the table; period_steps: control periods between releases (>= 1); writes
    the motors: its completion is a new command to the plant; solver: its cost grows with the
    solver's iterations (the `cap` policy bounds them); sporadic: released by another task's
    request (period_steps is then its minimum inter-arrival and its relative deadline); fast:
    the attitude loop, which a flight computer may run at a shorter period than the control
    period (Deployment.attitude_period_s)."""

    name: str
    period_steps: int = 1
    writes_motors: bool = False
    solver: bool = False
    sporadic: bool = False
    fast: bool = False
    doc: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("a task needs a name")
        if not (isinstance(self.period_steps, int) and self.period_steps >= 1):
            raise ValueError(
                f"task {self.name!r}: period_steps must be a whole number >= 1, "
                f"got {self.period_steps!r}"
            )


@dataclass(frozen=True)
class Task:
    """A declared task as the scheduler runs it: its priority (0 the highest), period and
    relative deadline in integer nanoseconds, and its overrun policy; `name` its
    declaration's (a field: the scheduler reads it at every step)."""

    decl: TaskDecl
    priority: int
    period_ns: int
    deadline_ns: int
    policy: str
    name: str = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", self.decl.name)


def rate_monotonic(
    decls: Sequence[TaskDecl],
    control_period_ns: int,
    policy: str = SKIP,
    fast_period_ns: int | None = None,
) -> tuple[Task, ...]:
    """The tasks of a declared table with rate-monotonic priorities (the shorter period the
    higher, ties in declaration order), implicit deadlines (= period) and `policy`; in
    priority order. A task's period is period_steps control periods, a fast task's
    fast_period_ns when given. ValueError for an empty table, a name given twice or an
    unknown policy."""
    if not decls:
        raise ValueError("a task table needs at least one task")
    names = [d.name for d in decls]
    if len(set(names)) != len(names):
        raise ValueError(f"a task table names a task twice: {', '.join(names)}")
    if policy not in OVERRUN_POLICIES:
        raise ValueError(
            f"overrun policy must be one of {', '.join(OVERRUN_POLICIES)}, got {policy!r}"
        )
    if not control_period_ns > 0:
        raise ValueError(f"control_period_ns must be > 0, got {control_period_ns!r}")
    periods_ns = [
        fast_period_ns if d.fast and fast_period_ns else d.period_steps * control_period_ns
        for d in decls
    ]
    order = sorted(range(len(decls)), key=lambda i: (periods_ns[i], i))
    return tuple(
        Task(decls[index], priority, periods_ns[index], periods_ns[index], policy)
        for priority, index in enumerate(order)
    )


def utilisation(costs_ns: Sequence[int], periods_ns: Sequence[int]) -> float:
    """Liu and Layland's U = sum C_i / T_i of a task set (1.0: the core fully busy)."""
    return sum(c / t for c, t in zip(costs_ns, periods_ns, strict=True))


def response_time_bound_ns(costs_ns: Sequence[int], periods_ns: Sequence[int]) -> list[int | None]:
    """The worst-case response time of each task of a fixed-priority set (in priority order,
    deadlines = periods) by response-time analysis (Joseph and Pandya; Audsley et al.):
    R_i = C_i + sum_{j < i} ceil(R_i / T_j) C_j, iterated from R_i = C_i to its fixed point.
    None where R_i passes T_i (the task can miss its deadline)."""
    bounds: list[int | None] = []
    for i, (cost, period) in enumerate(zip(costs_ns, periods_ns, strict=True)):
        response = cost
        while True:
            interference = sum(-(-response // periods_ns[j]) * costs_ns[j] for j in range(i))
            nxt = cost + interference
            if nxt == response or nxt > period:
                break
            response = nxt
        bounds.append(response if nxt <= period else None)
    return bounds
