"""The MPC's condensed QP on DAQP, the dual active-set solver (Arnström, Bemporad, Axehill 2022).

DAQP works on the dense QP (minimise 1/2 z' H z + q' z subject to l <= C z <= u): at setup it
factorises H = R' R and forms M = C R^-1 (m x n, dense) and, per solve, v = R^-T q. Each
iteration adds or removes one constraint of the working set (an active-set change), updating the
LDL' factor of M_A M_A'; a feasibility check computes the slacks of all m constraints (M u, m n
multiply-adds). The working set of the last solve is kept, so a solve starts from it (a warm
start: one or two active-set changes per step of a smooth flight). Its work is counted here, as
DAQP does it: QpWork(DAQP, n, m, nnz(R) = n(n+1)/2, nnz(M) = m n, iterations, the working
set's size at the solve's start and end), no refactorisations (the factorisation of H belongs
to setup, before the flight).
"""

from __future__ import annotations

import daqp
import numpy as np

from quadcosim.timing.work import DAQP, QpWork

DAQP_SOLVED_FLAGS = frozenset((1, 2, 4))
"""DAQP's exit flags of a solution (optimal, soft optimal, optimal within tolerance)."""
DAQP_ITERATION_LIMIT_FLAG = -4


class DaqpQp:
    """One MPC's QP set up on a daqp.Model; `solve` per step with the new linear cost.

    hessian (n, n) dense symmetric positive definite; constraint (m, n) dense; lower, upper (m,)
    bounds on constraint @ z; iteration_limit: DAQP's iter_limit (the MPC settings' max_iter).
    """

    def __init__(
        self,
        hessian: np.ndarray,
        constraint: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        iteration_limit: int,
    ) -> None:
        self._model = daqp.Model()
        variables = hessian.shape[0]
        flag, _ = self._model.setup(
            np.ascontiguousarray(hessian, dtype=float),
            np.zeros(variables),
            np.ascontiguousarray(constraint, dtype=float),
            np.ascontiguousarray(upper, dtype=float),
            np.ascontiguousarray(lower, dtype=float),
        )
        if flag < 0:
            raise ValueError(f"DAQP refused the MPC's QP at setup (exit flag {flag})")
        self.iteration_limit = iteration_limit
        self._model.settings = {"iter_limit": iteration_limit}
        rows = constraint.shape[0]
        self.size = QpWork(
            DAQP, variables, rows, variables * (variables + 1) // 2, rows * variables, 0
        )
        """The QP's sizes as DAQP works on them (dense R and M), no iterations yet."""
        self._works: dict[tuple[int, int, int], QpWork] = {}
        self.active = 0
        """The working set's size after the last solve (where the next one starts)."""

    def update_hessian(self, hessian: np.ndarray) -> None:
        """A new H (n, n) of the same size (new weights in a real-time flight): DAQP forms R
        and M again (update(H=...)); the working set of the last solve is kept."""
        if hessian.shape != (self.size.variables, self.size.variables):
            raise ValueError(
                f"update_hessian: H must be {self.size.variables} x {self.size.variables}, "
                f"got {hessian.shape}"
            )
        flag = self._model.update(H=np.ascontiguousarray(hessian, dtype=float))
        if flag is not None and int(flag) < 0:
            raise ValueError(f"DAQP refused the new Hessian (exit flag {flag})")

    def solve(self, gradient: np.ndarray, max_iter: int | None) -> tuple[np.ndarray, QpWork, int]:
        """(z (n,), the solve's work, exit flag) of the QP with linear cost `gradient`;
        max_iter caps the iterations of this solve (None: iteration_limit). A solve the cap
        stops returns DAQP's last solution (its iterate is not primal feasible before the end).
        The work counts DAQP's iterations and its working set at the start (the last solve's)
        and at the end (the constraints with a nonzero multiplier)."""
        limit = self.iteration_limit if max_iter is None else max_iter
        if self._model.settings["iter_limit"] != limit:
            self._model.settings = {"iter_limit": limit}
        self._model.update(f=gradient)
        z, _, flag, info = self._model.solve()
        start, self.active = self.active, int(np.count_nonzero(info["lam"]))
        return z, self.work(int(info["iterations"]), (start, self.active)), int(flag)

    def work(self, iterations: int, active: tuple[int, int] = (0, 0)) -> QpWork:
        """The QpWork of a solve of `iterations` active-set changes from a working set of
        active[0] constraints to one of active[1]."""
        key = (iterations, *active)
        work = self._works.get(key)
        if work is None:  # a few dozen distinct counts a flight: one object each
            work = self._works[key] = self.size.of_solve(iterations, 0, active)
        return work
