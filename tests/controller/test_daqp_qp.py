"""The MPC on DAQP: the same optimum as an independent solver, its work counted as DAQP did it,
the iteration cap, bad settings."""

from __future__ import annotations

import numpy as np
import pytest
from test_mpc import TIGHT, make_mpc, random_problem, solve_with_quadprog

from quadcosim.controller.config import MpcSettings
from quadcosim.controller.mpc import MpcSolveError
from quadcosim.timing.work import DAQP


@pytest.mark.parametrize("scale", [0.01, 0.5])
def test_daqp_equals_quadprog_on_random_states(scale: float) -> None:
    mpc, _ = make_mpc(solver=DAQP)
    rng = np.random.default_rng(int(scale * 1000))
    for _ in range(20):
        x0, u_prev, reference = random_problem(rng, scale)
        plan = mpc.solve(x0, u_prev, reference)
        expected = mpc.inputs_from(solve_with_quadprog(mpc, x0, u_prev, reference))
        np.testing.assert_allclose(plan.inputs, expected, atol=1e-6, rtol=0)


def test_daqp_and_osqp_agree_to_osqps_tolerance() -> None:
    daqp_mpc, _ = make_mpc(solver=DAQP)
    osqp_mpc, _ = make_mpc(**TIGHT)
    x0, u_prev, reference = random_problem(np.random.default_rng(8), 0.5)
    np.testing.assert_allclose(
        daqp_mpc.solve(x0, u_prev, reference).inputs,
        osqp_mpc.solve(x0, u_prev, reference).inputs,
        atol=1e-4,
    )


def test_the_work_is_daqps_dense_qp_and_its_active_set_changes() -> None:
    mpc, _ = make_mpc(solver=DAQP)
    n = m = 40  # Nc 10 x 4 inputs; one rotor-thrust row per input of each step
    x0, u_prev, reference = random_problem(np.random.default_rng(2), 0.5)
    first = mpc.solve(x0, u_prev, reference)
    assert (first.work.solver, first.work.variables, first.work.constraints) == (DAQP, n, m)
    assert first.work.hessian_nonzeros == n * (n + 1) // 2
    assert first.work.constraint_nonzeros == m * n
    assert first.work.iterations == first.iterations >= 1
    again = mpc.solve(x0, u_prev, reference)  # warm: the working set is already the optimum's
    assert again.iterations < first.iterations
    np.testing.assert_allclose(again.inputs, first.inputs, atol=1e-9)


def test_the_work_counts_the_working_set_at_the_start_and_the_end() -> None:
    """A cold solve starts from no active constraint and ends with those at a bound (the rows
    of C z at l or u, counted here from the solution, independently of DAQP's multipliers); the
    next solve starts from that working set. Its additions follow: a cold solve that ends with
    k active constraints added at least k of them."""
    from quadcosim.timing.cost_model import daqp_additions

    mpc, _ = make_mpc(solver=DAQP)
    x0, u_prev, reference = random_problem(np.random.default_rng(3), 0.5)
    first = mpc.solve(x0, u_prev, reference)
    rows = mpc.constraint @ first.inputs.ravel()
    at_bound = int(
        np.sum(np.isclose(rows, mpc.lower, atol=1e-7) | np.isclose(rows, mpc.upper, atol=1e-7))
    )
    assert first.work.active_start == 0 and first.work.active_end == at_bound > 0
    assert first.work.active_end <= daqp_additions(first.work) <= first.iterations
    second = mpc.solve(*random_problem(np.random.default_rng(4), 0.5))
    assert second.work.active_start == first.work.active_end


def test_a_capped_solve_returns_the_last_solution() -> None:
    mpc, _ = make_mpc(solver=DAQP)
    rng = np.random.default_rng(4)
    x0, u_prev, reference = random_problem(rng, 0.01)
    last = mpc.solve(x0, u_prev, reference)
    far = random_problem(rng, 0.5)
    capped = mpc.solve(*far, max_iter=1)
    assert capped.iterations <= 1
    np.testing.assert_allclose(capped.inputs, last.inputs)
    with pytest.raises(ValueError, match="max_iter must be >= 1"):
        mpc.solve(*far, max_iter=0)


def test_an_iteration_limit_reached_without_a_cap_fails_with_context() -> None:
    mpc, _ = make_mpc(solver=DAQP, max_iter=1)
    x0, u_prev, reference = random_problem(np.random.default_rng(1), 0.5)
    with pytest.raises(MpcSolveError, match=r"DAQP exit flag -4 .* at t = 1\.250 s"):
        mpc.solve(x0, u_prev, reference, t_s=1.25)


def test_an_unknown_solver_is_refused() -> None:
    with pytest.raises(ValueError, match="MpcSettings.solver must be one of osqp, daqp"):
        MpcSettings(solver="qpoases")
