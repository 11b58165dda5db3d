"""The cost model: the compute time of a task activation on a flight computer, from its work.

A pure function of the work counters (work.py) and the target's figures (targets.py reads
them from its file): cycles = sum of figure x count, time = cycles / clock. Every figure is a
number of CPU cycles per unit of work, fitted to emulated instruction counts of the same C code
on the target's core (docs/timing.md). So a flight with a target stays repeatable: the same
work costs the same time, whatever machine flies it.

A QP solve's cycles are linear in its terms (QP_TERMS), each a count made from the solve's
QpWork: a part per row (n + m) of each solve, a part per iteration (fixed, per row, per
nonzero of P's upper triangle, per nonzero of A) and a part per numeric factorisation (per
nonzero, and per n^3 for the dense Hessian block of a condensed MPC). A fixed part per solve,
a few hundred cycles of calls, is below what the fit resolves; the per-row figure holds it. The
termination checks (every check_termination = 10 iterations in the project's OSQP settings) are
in the per-iteration figures. Fixed-cost pieces (KernelWork) cost their figure per call.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from quadcosim.timing.work import DAQP, KERNEL_NAMES, OSQP, KernelWork, QpWork, StepWork

IDEAL = "ideal"
"""The target with no compute time: every activation takes 0 (flights as without a target)."""


@dataclass(frozen=True)
class QpTerm:
    """One term of a QP solve's cycles: the target file's key (cycles per unit), the count it
    multiplies (from a QpWork) and what that count is (for docs/timing.md)."""

    key: str
    count: Callable[[QpWork], float]
    unit: str


def _rows(work: QpWork) -> int:
    return work.variables + work.constraints


QP_TERMS = (
    QpTerm("solve_cycles_per_row", lambda w: float(_rows(w)), "row (n + m) per solve"),
    QpTerm("iteration_cycles", lambda w: float(w.iterations), "iteration"),
    QpTerm(
        "iteration_cycles_per_row",
        lambda w: float(w.iterations * _rows(w)),
        "row (n + m) per iteration",
    ),
    QpTerm(
        "iteration_cycles_per_hessian_nonzero",
        lambda w: float(w.iterations * w.hessian_nonzeros),
        "nonzero of P's upper triangle per iteration",
    ),
    QpTerm(
        "iteration_cycles_per_constraint_nonzero",
        lambda w: float(w.iterations * w.constraint_nonzeros),
        "nonzero of A per iteration",
    ),
    QpTerm(
        "factorisation_cycles_per_nonzero",
        lambda w: float(w.factorisations * (w.hessian_nonzeros + w.constraint_nonzeros + _rows(w))),
        "nonzero of the KKT matrix per factorisation",
    ),
    QpTerm(
        "factorisation_cycles_per_variable_cubed",
        lambda w: float(w.factorisations * w.variables**3),
        "n^3 per factorisation",
    ),
)
"""The terms of an OSQP solve's cycles, in the order of a target file's [osqp] table."""
QP_KEYS = tuple(term.key for term in QP_TERMS)


def daqp_additions(work: QpWork) -> float:
    """The constraints a DAQP solve added to its working set: of its iterations, the last
    finds the optimum and each other adds or removes one, so additions - removals is the
    working set's growth: (iterations - 1 + end - start) / 2, within [0, iterations]."""
    growth = work.active_end - work.active_start
    return min(max(0.5 * (work.iterations - 1 + growth), 0.0), float(work.iterations))


def daqp_active_squares(work: QpWork) -> float:
    """sum over a DAQP solve's iterations of |A|^2, the working set's size squared, with the
    size going from its start to its end in a straight line: iterations (s^2 + s e + e^2) / 3."""
    s, e = work.active_start, work.active_end
    return work.iterations * (s * s + s * e + e * e) / 3.0


DAQP_TERMS = (
    QpTerm("solve_cycles_per_row", lambda w: float(_rows(w)), "row (n + m) per solve"),
    QpTerm(
        "solve_cycles_per_constraint_nonzero",
        lambda w: float(w.constraint_nonzeros),
        "nonzero of M (m n) per solve: v, the bounds' shift, x, the final check",
    ),
    QpTerm("iteration_cycles", lambda w: float(w.iterations), "active-set change"),
    QpTerm(
        "iteration_cycles_per_constraint_nonzero",
        lambda w: float(w.iterations * w.constraint_nonzeros),
        "nonzero of M (m n) per active-set change: the slacks of every constraint",
    ),
    QpTerm(
        "addition_cycles_per_active_variable",
        lambda w: daqp_additions(w) * 0.5 * (w.active_start + w.active_end) * w.variables,
        "constraint added x |A| x n: the new row's products with the working set's rows",
    ),
    QpTerm(
        "iteration_cycles_per_active_squared",
        daqp_active_squares,
        "|A|^2 per active-set change: the LDL' factor's update and solves",
    ),
)
"""The terms of a DAQP solve's cycles (a dual active-set method on the dense QP: its
QpWork counts R's and M's dense nonzeros, controller/daqp_qp.py), in the order of a target
file's [daqp] table. Per-row and per-R-nonzero terms were tried and fitted to 0 on the
calibration's QPs (m = n on most of them: not separable from M's), so they are not terms. The
working set's size |A| (QpWork.active_start, active_end) prices what an active-set change
does beyond the slacks: an addition's products with the working set's rows (|A| n) and the
LDL' factor's update and solves (|A|^2); a removal's own products were tried and fitted 0."""
SOLVER_TERMS = {OSQP: QP_TERMS, DAQP: DAQP_TERMS}
"""Each QP solver's terms: a target file's table of that solver holds one figure per term."""


@dataclass(frozen=True)
class FlightComputer:
    """A target's figures: name, what it is, its clock [MHz], where its figures come from, and
    the cycles per unit of work: qp_cycles[solver] in SOLVER_TERMS[solver] order, kernel_cycles in
    work.KERNEL_NAMES order; core and calibration (informative) say what was emulated and by
    which run. The `ideal` target has clock 0 and no figures: it costs nothing."""

    name: str
    description: str
    clock_mhz: float
    source: str
    qp_cycles: Mapping[str, tuple[float, ...]]
    kernel_cycles: tuple[float, ...]
    core: str = ""
    calibration: str = ""

    @property
    def ideal(self) -> bool:
        return self.name == IDEAL and not self.kernel_cycles


IDEAL_COMPUTER = FlightComputer(
    IDEAL, "no compute time (flights as without a target)", 0.0, "", {}, ()
)


def solver_keys(solver: str) -> tuple[str, ...]:
    """The keys of a target file's table for `solver` (SOLVER_TERMS)."""
    return tuple(term.key for term in SOLVER_TERMS[solver])


def qp_counts(work: QpWork) -> tuple[float, ...]:
    """The counts of a solve's terms, in its solver's SOLVER_TERMS order."""
    return tuple(term.count(work) for term in SOLVER_TERMS[work.solver])


def qp_cycles(target: FlightComputer, work: QpWork) -> float:
    """CPU cycles of one QP solve on `target` (ValueError: the target has no figures for the
    solver)."""
    figures = target.qp_cycles.get(work.solver)
    if figures is None:
        known = ", ".join(target.qp_cycles) or "none"
        raise ValueError(
            f"flight computer {target.name!r} has no figures for QP solver {work.solver!r} "
            f"(it has: {known})"
        )
    return sum(f * c for f, c in zip(figures, qp_counts(work), strict=True))


def kernel_cycles(target: FlightComputer, work: KernelWork) -> float:
    """CPU cycles of the fixed-cost pieces counted in `work` on `target`."""
    return sum(f * c for f, c in zip(target.kernel_cycles, work.counts(), strict=True))


def cost_cycles(target: FlightComputer, work: StepWork | KernelWork | QpWork) -> float:
    """CPU cycles of `work` on `target` (0 on the ideal target)."""
    if target.ideal:
        return 0.0
    if isinstance(work, QpWork):
        return qp_cycles(target, work)
    if isinstance(work, KernelWork):
        return kernel_cycles(target, work)
    cycles = kernel_cycles(target, work.kernels)
    return cycles if work.qp is None else cycles + qp_cycles(target, work.qp)


def cost_us(target: FlightComputer, work: StepWork | KernelWork | QpWork) -> float:
    """Compute time [µs] of `work` on `target`: its cycles over the clock (0 on `ideal`)."""
    if target.ideal:
        return 0.0
    return cost_cycles(target, work) / target.clock_mhz


def kernel_figures(target: FlightComputer) -> dict[str, float]:
    """The target's cycles per call of each fixed-cost piece, by name (work.KERNEL_NAMES)."""
    return dict(zip(KERNEL_NAMES, target.kernel_cycles, strict=True))
