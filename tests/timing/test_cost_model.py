"""The cost model: a pure function of the work counters and a target's figures."""

from __future__ import annotations

import dataclasses

import pytest

from quadcosim.timing.cost_model import (
    IDEAL_COMPUTER,
    QP_KEYS,
    QP_TERMS,
    cost_cycles,
    cost_us,
    kernel_figures,
    qp_counts,
)
from quadcosim.timing.targets import load_flight_computer
from quadcosim.timing.work import KERNEL_NAMES, OSQP, KernelWork, QpWork, StepWork

SOLVE = QpWork(OSQP, 40, 40, 820, 120, 20, 0)


@pytest.fixture(scope="module")
def f405():
    return load_flight_computer("stm32f405")


def test_a_qp_solve_costs_its_terms_times_the_figures(f405) -> None:
    figures = dict(zip(QP_KEYS, f405.qp_cycles[OSQP], strict=True))
    by_hand = (
        figures["solve_cycles_per_row"] * 80
        + 20 * figures["iteration_cycles"]
        + 20 * 80 * figures["iteration_cycles_per_row"]
        + 20 * 820 * figures["iteration_cycles_per_hessian_nonzero"]
        + 20 * 120 * figures["iteration_cycles_per_constraint_nonzero"]
    )
    assert cost_cycles(f405, SOLVE) == pytest.approx(by_hand, rel=1e-12)
    assert cost_us(f405, SOLVE) == pytest.approx(by_hand / 168.0, rel=1e-12)


def test_each_iteration_and_each_factorisation_add_their_cost(f405) -> None:
    more = dataclasses.replace(SOLVE, iterations=SOLVE.iterations + 10)
    refactorised = dataclasses.replace(SOLVE, factorisations=1)
    figures = dict(zip(QP_KEYS, f405.qp_cycles[OSQP], strict=True))
    iteration = (
        figures["iteration_cycles"]
        + 80 * figures["iteration_cycles_per_row"]
        + 820 * figures["iteration_cycles_per_hessian_nonzero"]
        + 120 * figures["iteration_cycles_per_constraint_nonzero"]
    )
    factorisation = (820 + 120 + 80) * figures["factorisation_cycles_per_nonzero"] + 40**3 * (
        figures["factorisation_cycles_per_variable_cubed"]
    )
    assert cost_cycles(f405, more) - cost_cycles(f405, SOLVE) == pytest.approx(10 * iteration)
    assert cost_cycles(f405, refactorised) - cost_cycles(f405, SOLVE) == pytest.approx(
        factorisation
    )


def test_kernels_cost_their_calls(f405) -> None:
    figures = kernel_figures(f405)
    work = KernelWork(position_pid=1, fuzzy_lookups=4, mixer=2, mixer_saturations=1)
    expected = (
        figures["position_pid"]
        + 4 * figures["fuzzy_lookups"]
        + 2 * figures["mixer"]
        + figures["mixer_saturations"]
    )
    assert cost_cycles(f405, work) == pytest.approx(expected, rel=1e-12)


def test_a_step_costs_its_kernels_and_its_solve(f405) -> None:
    kernels = KernelWork(attitude_loop=1, reference_rows=21)
    step = StepWork(kernels, SOLVE)
    assert cost_us(f405, step) == pytest.approx(cost_us(f405, kernels) + cost_us(f405, SOLVE))
    assert cost_us(f405, StepWork(kernels)) == cost_us(f405, kernels)


def test_the_ideal_target_costs_nothing() -> None:
    assert IDEAL_COMPUTER.ideal
    for work in (SOLVE, KernelWork(mixer=1), StepWork(KernelWork(position_pid=3), SOLVE)):
        assert cost_us(IDEAL_COMPUTER, work) == 0.0
        assert cost_cycles(IDEAL_COMPUTER, work) == 0.0


def test_a_faster_clock_takes_less_time_for_the_same_cycles(f405) -> None:
    faster = dataclasses.replace(f405, clock_mhz=2 * f405.clock_mhz)
    assert cost_us(faster, SOLVE) == pytest.approx(cost_us(f405, SOLVE) / 2)


def test_a_solver_without_figures_is_an_error_naming_it(f405) -> None:
    osqp_only = dataclasses.replace(f405, qp_cycles={"osqp": f405.qp_cycles["osqp"]})
    with pytest.raises(ValueError, match="no figures for QP solver 'daqp'.*osqp"):
        cost_us(osqp_only, dataclasses.replace(SOLVE, solver="daqp"))


def test_work_counts_add_field_by_field() -> None:
    a = KernelWork(position_pid=1, mixer=1)
    b = KernelWork(mixer=2, trigger_blend=1)
    total = a + b
    assert total == KernelWork(position_pid=1, mixer=3, trigger_blend=1)
    assert total.counts() == tuple(getattr(total, name) for name in KERNEL_NAMES)


def test_the_terms_count_from_the_work() -> None:
    counts = dict(zip(QP_KEYS, qp_counts(SOLVE), strict=True))
    assert counts["solve_cycles_per_row"] == 80
    assert counts["iteration_cycles_per_hessian_nonzero"] == 20 * 820
    assert counts["factorisation_cycles_per_variable_cubed"] == 0
    assert len(QP_TERMS) == len(set(QP_KEYS))
