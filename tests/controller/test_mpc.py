"""The MPC QP: OSQP against an independent solver (quadprog), constraints, unconstrained optimum."""

from __future__ import annotations

import dataclasses
import os
import signal
import threading

import numpy as np
import pytest
import quadprog

from quadcosim.controller.config import ControllerConfig, MpcSettings
from quadcosim.controller.linear_model import N_STATES
from quadcosim.controller.mpc import LinearMpc, MpcSolveError
from quadcosim.controller.mpc_models import full_model, rotor_from_input

TIGHT = dict(eps_abs=1e-9, eps_rel=1e-9, max_iter=200_000)


def make_mpc(**settings) -> tuple[LinearMpc, ControllerConfig]:
    config = ControllerConfig(mpc=MpcSettings(**settings))
    return LinearMpc(full_model(config), config.mpc), config


def random_problem(
    rng: np.random.Generator, scale: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A state near hover, a last input near hover, a reference near the origin."""
    x0 = rng.normal(size=N_STATES) * scale
    u_prev = np.array([1.4 * 9.81, 0.0, 0.0, 0.0]) + rng.normal(size=4) * np.array(
        [1.0, 0.05, 0.05, 0.01]
    )
    reference = np.zeros((21, N_STATES))
    reference[:, 0] = rng.normal() * scale
    reference[:, 2] = rng.normal() * scale
    reference[:, 4] = 1.0 + rng.normal() * scale
    x0[4] += 1.0
    return x0, u_prev, reference


def solve_with_quadprog(mpc: LinearMpc, x0, u_prev, reference) -> np.ndarray:
    qp = mpc.qp(x0, u_prev, reference)
    constraints = np.vstack([qp.constraint, -qp.constraint]).T
    bounds = np.concatenate([qp.lower, -qp.upper])
    return quadprog.solve_qp(qp.hessian, -qp.gradient, constraints, bounds)[0]


@pytest.mark.parametrize("scale", [0.01, 0.1, 0.5])
def test_osqp_equals_quadprog_on_random_states(scale: float) -> None:
    mpc, _ = make_mpc(**TIGHT)
    rng = np.random.default_rng(int(scale * 1000))
    for _ in range(20):
        x0, u_prev, reference = random_problem(rng, scale)
        plan = mpc.solve(x0, u_prev, reference)
        expected = mpc.inputs_from(solve_with_quadprog(mpc, x0, u_prev, reference))
        np.testing.assert_allclose(plan.inputs, expected, atol=1e-4, rtol=0)


def test_rotor_limits_are_respected_when_active() -> None:
    mpc, config = make_mpc(**TIGHT)
    x0 = np.zeros(N_STATES)
    reference = np.zeros((21, N_STATES))
    reference[:, 4] = 5.0  # 5 m climb: saturates the rotors
    reference[:, 0] = 3.0  # and 3 m sideways
    plan = mpc.solve(x0, mpc.equilibrium_input, reference)
    rotors = plan.inputs @ rotor_from_input(config.vehicle).T
    f_max = config.vehicle.max_rotor_thrust_n
    assert rotors.max() == pytest.approx(f_max, abs=1e-5)  # a limit is active ...
    assert rotors.min() >= -1e-6 and rotors.max() <= f_max + 1e-6  # ... and none is exceeded


def test_unconstrained_solution_matches_the_analytic_optimum() -> None:
    mpc, _ = make_mpc(**TIGHT)
    rng = np.random.default_rng(3)
    x0, u_prev, reference = random_problem(rng, 0.005)
    qp = mpc.qp(x0, u_prev, reference)
    z_star = np.linalg.solve(qp.hessian, -qp.gradient)
    assert np.all(qp.constraint @ z_star > qp.lower) and np.all(qp.constraint @ z_star < qp.upper)
    plan = mpc.solve(x0, u_prev, reference)
    np.testing.assert_allclose(plan.inputs, mpc.inputs_from(z_star), atol=1e-6)


def test_prediction_matches_stepping_the_model() -> None:
    mpc, _ = make_mpc()
    rng = np.random.default_rng(5)
    x0, u_prev, reference = random_problem(rng, 0.05)
    plan = mpc.solve(x0, u_prev, reference)
    predicted = mpc.predict(x0, plan.inputs)
    x = x0.copy()
    model = mpc.model
    for k in range(mpc.horizon):
        u = plan.inputs[min(k, mpc.control_horizon - 1)]
        x = model.a @ x + model.b @ (u - model.equilibrium_input)
        np.testing.assert_allclose(predicted[k], x, atol=1e-9)


def test_zero_error_at_hover_gives_hover_input() -> None:
    mpc, _ = make_mpc(**TIGHT)
    x0 = np.zeros(N_STATES)
    x0[4] = 1.0
    reference = np.zeros((21, N_STATES))
    reference[:, 4] = 1.0
    plan = mpc.solve(x0, mpc.equilibrium_input, reference)
    np.testing.assert_allclose(plan.inputs, np.tile(mpc.equilibrium_input, (10, 1)), atol=1e-6)


def test_wrong_reference_shape_is_rejected() -> None:
    mpc, _ = make_mpc()
    with pytest.raises(ValueError, match=r"reference must have shape \(21, 12\)"):
        mpc.solve(np.zeros(N_STATES), mpc.equilibrium_input, np.zeros((20, N_STATES)))


def test_unsolved_qp_raises_with_context() -> None:
    mpc, _ = make_mpc(max_iter=1)
    x0, u_prev, reference = random_problem(np.random.default_rng(1), 0.3)
    with pytest.raises(MpcSolveError, match=r"OSQP status .* at t = 1\.250 s"):
        mpc.solve(x0, u_prev, reference, t_s=1.25)


def test_settings_reject_control_horizon_longer_than_prediction() -> None:
    with pytest.raises(ValueError, match="control_horizon_steps"):
        dataclasses.replace(MpcSettings(), control_horizon_steps=30)


def test_a_plan_keeps_its_inputs_when_the_solver_solves_again() -> None:
    """The plan holds its own array (OSQP's solution.x is a new array on every access)."""
    mpc, _ = make_mpc()
    rng = np.random.default_rng(7)
    plan = mpc.solve(*random_problem(rng, 0.1))
    kept = plan.inputs.copy()
    mpc.solve(*random_problem(rng, 0.1))
    np.testing.assert_array_equal(plan.inputs, kept)


def test_reset_forgets_the_warm_start_so_a_sequence_of_solves_repeats_exactly() -> None:
    rng = np.random.default_rng(9)
    problems = [random_problem(rng, 0.2) for _ in range(6)]
    mpc, _ = make_mpc()
    first = [mpc.solve(*problem).inputs for problem in problems]
    carried_over = mpc.solve(*problems[0]).inputs  # warm-started from the last solve
    mpc.reset()
    again = [mpc.solve(*problem).inputs for problem in problems]
    for before, after in zip(first, again, strict=True):
        np.testing.assert_array_equal(after, before)
    assert not np.array_equal(carried_over, first[0])  # so the reset is what made them equal


def test_a_capped_solve_osqp_calls_inaccurate_flies_its_last_iterate() -> None:
    """OSQP ends a capped solve as 'solved inaccurate' when its iterate meets the looser
    tolerances at the limit (every `cap` flight of deployment-mpc aborted on it)."""
    x0, u_prev, reference = random_problem(np.random.default_rng(13), 0.5)
    mpc, _ = make_mpc()
    plan = mpc.solve(x0, u_prev, reference, max_iter=53)
    assert plan.iterations == 53 and mpc._step_solver.info.status == "solved inaccurate"
    exact = make_mpc(**TIGHT)[0].solve(x0, u_prev, reference)
    assert np.abs(plan.inputs - exact.inputs).max() < 0.05 * np.abs(exact.inputs).max()


INTERRUPT_TRIALS = 100
"""Ctrl-Cs sent while solves run back to back. Before OSQP's flag was read after each solve,
6 of 100 (twice, this machine, December 2026) landed in OSQP's handler after its last check
and were lost."""


def _with_sigint(handler):
    """Run the test body with SIGINT's disposition set to `handler` (whatever the suite was
    started with: a background job inherits it ignored), restored after."""
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("Python runs signal handlers in the main thread only")
    return signal.signal(signal.SIGINT, handler)


def _sigint_timer(trial: int) -> threading.Timer:
    """A timer (to start) that sends this process SIGINT 0-0.4 ms after it starts."""
    return threading.Timer(0.0001 * (trial % 5), os.kill, (os.getpid(), signal.SIGINT))


def test_a_ctrl_c_during_a_solve_is_never_lost() -> None:
    mpc, _ = make_mpc()
    x0, u_prev, reference = random_problem(np.random.default_rng(7), 0.1)
    lost, before = 0, _with_sigint(signal.default_int_handler)
    try:
        for trial in range(INTERRUPT_TRIALS):
            timer = _sigint_timer(trial)
            try:
                timer.start()  # the Ctrl-C may come before the first solve, even here
                for _ in range(20_000):  # a few seconds at most: far past the timer
                    mpc.solve(x0, u_prev, reference)
                lost += 1
            except KeyboardInterrupt:
                pass
            finally:
                timer.join()
    finally:
        signal.signal(signal.SIGINT, before)
    assert lost == 0


def test_an_ignored_sigint_during_a_solve_stays_ignored() -> None:
    """OSQP's own handler catches it while solving; the caller (nohup, a background job)
    ignores it, so the solves go on and each still reaches 'solved'."""
    mpc, _ = make_mpc()
    x0, u_prev, reference = random_problem(np.random.default_rng(7), 0.1)
    before = _with_sigint(signal.SIG_IGN)
    try:
        for trial in range(20):
            timer = _sigint_timer(trial)
            timer.start()
            plans = [mpc.solve(x0, u_prev, reference) for _ in range(50)]
            timer.join()
            assert all(np.all(np.isfinite(plan.inputs)) for plan in plans)
    finally:
        signal.signal(signal.SIGINT, before)
