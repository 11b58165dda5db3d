"""An MPC's QP as a flight computer would hold it: OSQP's generated C code, and the solves of
a flight recorded for replay (the timing calibration's input, docs/timing.md).

`write_solver_code` sets up a fresh LinearMpc and has OSQP generate its embedded C workspace
(mode 2, "matrices": the KKT factorisation done here, refactorisation on the target for rho
updates; single precision), so the target runs exactly the solver the flights use (OSQP 1.x,
the C sources the osqp wheel ships for code generation). `gradient_map` gives the linear cost
as q = G p + c over one parameter vector p, which the target computes itself. `SolveRecorder`
wraps a LinearMpc and keeps each solve's parameters and work.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from quadcosim.controller.mpc import LinearMpc, MpcPlan
from quadcosim.timing.work import QpWork

SOLVER_PREFIX = "qp_"
"""The generated workspace's prefix: qp_workspace.c defines `OSQPSolver qp_solver`."""


def write_solver_code(mpc: LinearMpc, folder: Path) -> Path:
    """OSQP's embedded C code for `mpc`'s QP, set up afresh (no warm start, the initial rho),
    into `folder` (replaced): the solver sources, osqp_configure.h, qp_workspace.c/h."""
    fresh = LinearMpc(mpc.model, mpc.settings)
    shutil.rmtree(folder, ignore_errors=True)
    fresh._solver.codegen(
        str(folder),
        parameters="matrices",
        extension_name=None,
        use_float=True,
        force_rewrite=True,
        prefix=SOLVER_PREFIX,
    )
    return folder


def gradient_map(mpc: LinearMpc) -> tuple[np.ndarray, np.ndarray]:
    """(G (n, p), c (n,)): the QP's linear cost is q = G p + c for p = parameter_vector(...)."""
    blocks = [mpc._gradient_x, mpc._gradient_u, -mpc._gradient_map]
    if mpc.disturbance_lifted is not None:
        blocks.append(mpc._gradient_d)
    return np.hstack(blocks), mpc._gradient_const.copy()


def parameter_vector(
    x0: np.ndarray, u_prev: np.ndarray, reference: np.ndarray, disturbance: np.ndarray | None
) -> np.ndarray:
    """p = [x0, u_prev, reference rows x_1..x_Np, disturbance] (gradient_map's order)."""
    parts = [x0, u_prev, reference[1:].ravel()]
    if disturbance is not None:
        parts.append(disturbance)
    return np.concatenate(parts)


class RecordedSolve(NamedTuple):
    """One solve of a flight: its parameter vector, its work, the first input it gave."""

    parameters: np.ndarray
    work: QpWork
    first_input: np.ndarray


class SolveRecorder:
    """A LinearMpc that records its first `limit` solves (RecordedSolve) and is otherwise the
    MPC it wraps (every other attribute is the wrapped one's)."""

    def __init__(self, mpc: LinearMpc, limit: int) -> None:
        self.wrapped = mpc
        self.limit = limit
        self.solves: list[RecordedSolve] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.wrapped, name)

    def solve(
        self,
        x0: np.ndarray,
        u_prev: np.ndarray,
        reference: np.ndarray,
        t_s: float = float("nan"),
        disturbance: np.ndarray | None = None,
    ) -> MpcPlan:
        plan = self.wrapped.solve(x0, u_prev, reference, t_s, disturbance)
        if len(self.solves) < self.limit and plan.work is not None:
            parameters = parameter_vector(x0, u_prev, reference, disturbance)
            self.solves.append(RecordedSolve(parameters, plan.work, plan.inputs[0].copy()))
        return plan
