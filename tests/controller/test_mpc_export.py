"""An MPC's QP for the flight computer: the linear cost as one map, the recorded solves, the
generated C workspace."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.disturbance_observer import disturbance_input
from quadcosim.controller.mpc import LinearMpc
from quadcosim.controller.mpc_export import (
    SolveRecorder,
    gradient_map,
    parameter_vector,
    write_solver_code,
)
from quadcosim.controller.mpc_models import cascade_model, full_model

CONFIG = ControllerConfig()


def _problem(rng: np.random.Generator, disturbed: bool):
    x0 = rng.normal(size=12) * 0.1
    u_prev = np.array([CONFIG.vehicle.hover_thrust_n, 0.0, 0.0, 0.0]) + rng.normal(size=4) * 0.01
    reference = rng.normal(size=(CONFIG.mpc.horizon_steps + 1, 12)) * 0.1
    return x0, u_prev, reference, (rng.normal(size=4) * 0.1 if disturbed else None)


@pytest.mark.parametrize("disturbed", [False, True])
@pytest.mark.parametrize("model", [full_model, cascade_model])
def test_the_map_gives_the_mpcs_linear_cost(model, disturbed) -> None:
    plain = model(CONFIG)
    built = (
        dataclasses.replace(plain, disturbance=disturbance_input(CONFIG)) if disturbed else plain
    )
    mpc = LinearMpc(built, CONFIG.mpc)
    g, c = gradient_map(mpc)
    x0, u_prev, reference, disturbance = _problem(np.random.default_rng(3), disturbed)
    q = mpc.qp(x0, u_prev, reference, disturbance).gradient
    p = parameter_vector(x0, u_prev, reference, disturbance)
    assert g.shape == (mpc.qp_size.variables, len(p))
    assert g.shape[0] * g.shape[1] == mpc.plan_kernels.gradient_multiply_adds
    np.testing.assert_allclose(g @ p + c, q, rtol=1e-12, atol=1e-9 * np.abs(q).max())


def test_the_recorder_keeps_the_first_solves_and_changes_nothing() -> None:
    x0, u_prev, reference, _ = _problem(np.random.default_rng(4), False)
    plain = LinearMpc(full_model(CONFIG), CONFIG.mpc)
    recorder = SolveRecorder(LinearMpc(full_model(CONFIG), CONFIG.mpc), limit=1)
    for _ in range(2):
        expected, got = plain.solve(x0, u_prev, reference), recorder.solve(x0, u_prev, reference)
        np.testing.assert_array_equal(got.inputs, expected.inputs)
    assert len(recorder.solves) == 1
    np.testing.assert_array_equal(
        recorder.solves[0].parameters, parameter_vector(x0, u_prev, reference, None)
    )
    assert recorder.horizon == plain.horizon  # the wrapped MPC's attributes


def test_the_generated_workspace_is_single_precision_and_refactorisable(tmp_path) -> None:
    folder = write_solver_code(LinearMpc(full_model(CONFIG), CONFIG.mpc), tmp_path / "osqp")
    configure = (folder / "osqp_configure.h").read_text()
    assert "#define OSQP_USE_FLOAT" in configure and "OSQP_EMBEDDED_MODE 2" in configure
    assert "OSQPSolver qp_solver" in (folder / "qp_workspace.h").read_text()
    assert (folder / "src" / "osqp_api.c").is_file()
