"""The work counters the controllers make: OSQP's own counts, the QP's sizes, each piece."""

from __future__ import annotations

import numpy as np
import osqp
import pytest
import scipy.sparse as sparse

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.mpc import LinearMpc, osqp_options
from quadcosim.controller.mpc_models import cascade_model, full_model
from quadcosim.timing.work import OSQP, KernelWork

CONFIG = ControllerConfig()
HOVER_U = np.array([CONFIG.vehicle.hover_thrust_n, 0.0, 0.0, 0.0])


def _start_and_reference(distance_m: float) -> tuple[np.ndarray, np.ndarray]:
    x0 = np.zeros(12)
    x0[4] = 1.0
    reference = np.zeros((CONFIG.mpc.horizon_steps + 1, 12))
    reference[:, 0], reference[:, 4] = distance_m, 1.0
    return x0, reference


def _wrapper_solve(mpc: LinearMpc, x0: np.ndarray, reference: np.ndarray):
    """The same QP solved through OSQP's public Python API with the MPC's settings (set up
    with q = 0 as the MPC is, so the scaling is the same, then q updated)."""
    qp, s = mpc.qp(x0, HOVER_U, reference), mpc.settings
    solver = osqp.OSQP()
    solver.setup(
        sparse.csc_matrix(np.triu(qp.hessian)),
        np.zeros_like(qp.gradient),
        sparse.csc_matrix(qp.constraint),
        qp.lower,
        qp.upper,
        **osqp_options(s),
    )
    solver.update(q=qp.gradient)
    return solver.solve(raise_error=True)


@pytest.mark.parametrize("distance_m", [0.05, 1.0, 3.0])
def test_a_solves_counts_are_osqps_own(distance_m) -> None:
    mpc = LinearMpc(full_model(CONFIG), CONFIG.mpc)
    x0, reference = _start_and_reference(distance_m)
    plan = mpc.solve(x0, HOVER_U, reference)
    info = _wrapper_solve(mpc, x0, reference).info
    assert plan.work.iterations == info.iter == plan.iterations
    assert plan.work.factorisations == info.rho_updates


def test_a_cold_far_solve_refactorises_and_says_so() -> None:
    mpc = LinearMpc(full_model(CONFIG), CONFIG.mpc)
    plan = mpc.solve(*(lambda x, r: (x, HOVER_U, r))(*_start_and_reference(1.0)))
    assert plan.work.factorisations >= 1  # the rho update of a long cold solve
    near = LinearMpc(full_model(CONFIG), CONFIG.mpc)
    assert (
        near.solve(*(lambda x, r: (x, HOVER_U, r))(*_start_and_reference(0.0))).work.factorisations
        == 0
    )


@pytest.mark.parametrize("model", [full_model, cascade_model])
def test_the_qp_sizes_are_its_matrices(model) -> None:
    mpc = LinearMpc(model(CONFIG), CONFIG.mpc)
    size = mpc.qp_size
    n = 4 * CONFIG.mpc.control_horizon_steps
    assert (size.solver, size.variables, size.constraints) == (OSQP, n, n)
    assert size.hessian_nonzeros == np.count_nonzero(np.triu(mpc.hessian)) == n * (n + 1) // 2
    assert size.constraint_nonzeros == np.count_nonzero(mpc.constraint)
    parameters = 12 + 4 + 12 * CONFIG.mpc.horizon_steps
    assert mpc.plan_kernels == KernelWork(
        mpc_prepare=1,
        reference_rows=CONFIG.mpc.horizon_steps + 1,
        gradient_multiply_adds=n * parameters,
    )


def _hover_step() -> tuple[VehicleState, ReferencePreview]:
    rows = CONFIG.preview_steps
    state = VehicleState.hover_at(np.array([0.0, 0.0, 1.0]))
    positions = np.tile([0.3, 0.0, 1.0], (rows, 1))
    zeros = np.zeros((rows, 3))
    preview = ReferencePreview(
        np.arange(rows) * CONFIG.control_period_s,
        positions,
        zeros,
        zeros,
        np.zeros(rows),
        np.zeros(rows),
    )
    return state, preview


@pytest.fixture(scope="module")
def step_works():
    """Each controller's step_work after two updates at 0.3 m from its reference."""
    state, preview = _hover_step()
    works = {}
    for name in ("pid", "mpc", "cascade", "parallel", "parallel-of", "mpc-of"):
        controller = make_controller(name, CONFIG)
        controller.update(0.0, state, preview)
        first = controller.step_work
        controller.update(CONFIG.control_period_s, state, preview)
        works[name] = (first, controller.step_work, controller)
    return works


def test_each_controller_counts_its_pieces(step_works) -> None:
    mpc_plan = LinearMpc(full_model(CONFIG), CONFIG.mpc).plan_kernels
    pid = KernelWork(position_pid=1, fuzzy_lookups=3, thrust_attitude=1, attitude_loop=1)
    assert step_works["pid"][1].kernels == pid and step_works["pid"][1].qp is None
    assert step_works["mpc"][1].kernels == mpc_plan
    assert step_works["cascade"][1].kernels == mpc_plan + KernelWork(attitude_loop=1)
    parallel_first = step_works["parallel"][0]
    assert parallel_first.kernels == pid + KernelWork(fuzzy_lookups=1, trigger_blend=1) + mpc_plan
    offset_free = step_works["mpc-of"][1].kernels
    assert offset_free.observer_update == 1 and offset_free.mixer == 1
    assert offset_free.gradient_multiply_adds == mpc_plan.gradient_multiply_adds + 40 * 4


def test_a_solved_step_carries_its_solve_and_a_replayed_one_none(step_works) -> None:
    for name in ("mpc", "cascade"):
        first, second, controller = step_works[name]
        assert first.qp is not None and second.qp is not None
        assert second.qp.iterations > 0
    first, second, controller = step_works["parallel"]
    assert first.qp is not None  # no plan yet: solved
    assert controller.trigger.solves in (1, 2)
    assert (second.qp is not None) == (controller.trigger.solves == 2)


def test_the_mixer_says_when_it_saturated() -> None:
    mixer = Mixer(CONFIG.vehicle)
    mixer.rotor_thrusts(HOVER_U)
    assert not mixer.last_saturated
    mixer.rotor_thrusts(HOVER_U + np.array([0.0, 4.0, 0.0, 0.0]))
    assert mixer.last_saturated
