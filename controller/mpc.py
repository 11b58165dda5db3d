"""Linear MPC on OSQP: condensed QP, built once; per step only the linear cost q is updated.

Decision vector (n = m * Nc, m inputs), the absolute inputs of the control horizon:
    z = [U_0(u_1..u_m), U_1(u_1..u_m), ..., U_{Nc-1}(u_1..u_m)]
held after it: U_k = U_{Nc-1} for Nc <= k < Np. Cost over the prediction horizon Np (x_1..x_Np):
    sum_k (x_k - r_k)' Q (x_k - r_k) + (x_Np - r_Np)' P (x_Np - r_Np) + sum_j dU_j' R dU_j
with the input increments dU_0 = U_0 - U_prev (the last applied input), dU_j = U_j - U_{j-1}, and
the terminal weight P from the discrete Riccati equation. Constraints: lower <= G U_k <= upper for
k = 0..Nc-1 (for the full model: every rotor thrust in [0, f_max]).
A model may carry a disturbance input B_d (offset-free MPC, offset_free.py): a disturbance
estimate d held over the horizon adds the affine term D d to the predicted states, so only q
gains a term; H, C, l, u and the size of the QP stay those of the model without it.
OSQP form: minimise 1/2 z' H z + q' z subject to l <= C z <= u; H, C, l and u never change
(absolute inputs rather than increments as variables: constant, block-diagonal constraints and a
better conditioned H; the cost is the same).
"""

from __future__ import annotations

import signal
import time
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import osqp
import scipy.linalg
import scipy.sparse as sparse

from quadcosim.controller.config import MpcSettings
from quadcosim.controller.daqp_qp import DAQP_ITERATION_LIMIT_FLAG, DAQP_SOLVED_FLAGS, DaqpQp
from quadcosim.controller.osqp_extension import extension_solver, interrupt_flag
from quadcosim.errors import FlightFailed
from quadcosim.timing.work import DAQP, OSQP, KernelWork, QpWork
from quadcosim.units import NS_PER_MS


class MpcSolveError(FlightFailed):
    """OSQP did not return a solution; the message names the status, the time and the state."""


@dataclass(frozen=True)
class MpcModel:
    """A discrete linear prediction model x+ = A x + B (U - U_eq) with its weights and limits.

    a (n, n), b (n, m); q_stage (n, n) and terminal (n, n) state weights; r_increment (m,)
    weights on input increments; equilibrium_input (m,) the U of the linearisation point;
    constraint (c, m) with lower, upper (c,) bounds on constraint @ U_k (absolute U).
    disturbance (n, d) or None: B_d of x+ = A x + B (U - U_eq) + B_d d, for a disturbance d held
    constant over the horizon (offset-free MPC); None: no disturbance term.
    """

    a: np.ndarray
    b: np.ndarray
    q_stage: np.ndarray
    terminal: np.ndarray
    r_increment: np.ndarray
    equilibrium_input: np.ndarray
    constraint: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    disturbance: np.ndarray | None = None


def riccati_terminal(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Terminal weight P solving the discrete algebraic Riccati equation for (A, B, Q, R)."""
    return scipy.linalg.solve_discrete_are(a, b, q, r)


class MpcPlan(NamedTuple):
    """One MPC solution: inputs (Nc, m) absolute U sequence, solve_ms OSQP's solve time [ms],
    iterations, and the solve's work (timing.work.QpWork: sizes, iterations, refactorisations,
    from OSQP's own info). `LinearMpc.predict` gives the states the plan leads to. (A
    NamedTuple: one is made per solve.)"""

    inputs: np.ndarray
    solve_ms: float
    iterations: int
    work: QpWork | None = None


@dataclass(frozen=True)
class QpMatrices:
    """The dense QP of one step, for inspection and independent checks."""

    hessian: np.ndarray
    gradient: np.ndarray
    constraint: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def osqp_options(settings: MpcSettings) -> dict[str, bool | float | int]:
    """OSQP's setup options of every MPC: warm started, unpolished, the settings' tolerances,
    iteration limit and termination check."""
    return {
        "verbose": False,
        "warm_starting": True,
        "polishing": False,
        "eps_abs": settings.eps_abs,
        "eps_rel": settings.eps_rel,
        "max_iter": settings.max_iter,
        "check_termination": settings.check_termination,
    }


class LinearMpc:
    """Condensed MPC for one model; `solve` is the per-step call."""

    def __init__(self, model: MpcModel, settings: MpcSettings) -> None:
        self.model = model
        self.settings = settings
        self.horizon = settings.horizon_steps
        self.control_horizon = settings.control_horizon_steps
        self.n_states, self.n_inputs = model.b.shape
        self._build_prediction()
        self._build_cost()
        self._build_constraints()
        self._setup_solver()
        parameters = self.n_states + self.n_inputs + self._gradient_map.shape[1]
        if self.disturbance_lifted is not None:
            parameters += self._gradient_d.shape[1]
        self.plan_kernels = KernelWork(
            mpc_prepare=1,
            reference_rows=self.horizon + 1,
            gradient_multiply_adds=self.hessian.shape[0] * parameters,
        )
        """The fixed-cost work of one plan besides the solve: its channel's state vector and
        Np + 1 reference rows (linear_model), the linear cost q (n x parameters
        multiply-adds: x0, u_prev, the reference rows x_1..x_Np, the disturbance)."""

    def reset(self) -> None:
        """Forget what earlier solves left in the solver, its warm start and adapted step size
        rho: the QP is set up again, so the next solve is that of a new LinearMpc (~1 ms)."""
        self._setup_solver()

    @property
    def equilibrium_input(self) -> np.ndarray:
        return self.model.equilibrium_input

    # ---- construction ----------------------------------------------------------------------
    def _build_prediction(self) -> None:
        """X = free_x @ x0 + offset + lifted @ z, X = [x_1; ...; x_Np]."""
        a, b = self.model.a, self.model.b
        n, m, np_, nc = self.n_states, self.n_inputs, self.horizon, self.control_horizon
        powers = [np.eye(n)]
        for _ in range(np_):
            powers.append(a @ powers[-1])
        gamma = np.zeros((np_ * n, np_ * m))  # x_k from du_0..du_{k-1}, du = U - U_eq
        for k in range(1, np_ + 1):
            for i in range(k):
                gamma[(k - 1) * n : k * n, i * m : (i + 1) * m] = powers[k - 1 - i] @ b
        hold = np.zeros((np_ * m, nc * m))  # U_i = z_{min(i, Nc-1)}
        for i in range(np_):
            j = min(i, nc - 1)
            hold[i * m : (i + 1) * m, j * m : (j + 1) * m] = np.eye(m)
        self.free_x = np.vstack(powers[1:])
        self.offset = -gamma @ np.tile(self.model.equilibrium_input, np_)
        self.lifted = gamma @ hold
        self.disturbance_lifted = None  # D (Np n, d): X gains D @ d for a held disturbance d
        if self.model.disturbance is not None:
            sums = np.cumsum(np.stack(powers[:np_]), axis=0)  # I, I + A, ..., sum A^0..A^(Np-1)
            self.disturbance_lifted = np.vstack([s_k @ self.model.disturbance for s_k in sums])

    def _build_cost(self) -> None:
        nc, m = self.control_horizon, self.n_inputs
        weights = [self.model.q_stage] * self.horizon
        weights[-1] = self.model.q_stage + self.model.terminal
        q_bar = scipy.linalg.block_diag(*weights)
        r_bar = np.kron(np.eye(nc), np.diag(self.model.r_increment))
        difference = np.eye(nc * m) - np.eye(nc * m, k=-m)  # dU = difference @ z - first @ U_prev
        first = np.zeros((nc * m, m))
        first[:m] = np.eye(m)
        hessian = 2.0 * (self.lifted.T @ q_bar @ self.lifted + difference.T @ r_bar @ difference)
        self.hessian = 0.5 * (hessian + hessian.T)
        self._gradient_map = 2.0 * self.lifted.T @ q_bar  # q = map @ (free - ref) + ...
        self._gradient_x = self._gradient_map @ self.free_x
        self._gradient_const = self._gradient_map @ self.offset
        self._gradient_u = -2.0 * difference.T @ r_bar @ first
        if self.disturbance_lifted is not None:
            self._gradient_d = self._gradient_map @ self.disturbance_lifted

    def _build_constraints(self) -> None:
        nc = self.control_horizon
        self.constraint = np.kron(np.eye(nc), self.model.constraint)
        self.lower = np.tile(self.model.lower, nc)
        self.upper = np.tile(self.model.upper, nc)

    def _setup_solver(self) -> None:
        s = self.settings
        self._daqp = None
        if s.solver == DAQP:
            self._daqp = DaqpQp(self.hessian, self.constraint, self.lower, self.upper, s.max_iter)
            self.qp_size = self._daqp.size
            return
        hessian_triu = sparse.csc_matrix(np.triu(self.hessian))
        constraint = sparse.csc_matrix(self.constraint)
        rows, variables = constraint.shape
        self.qp_size = QpWork(OSQP, variables, rows, hessian_triu.nnz, constraint.nnz, 0)
        """The QP's sizes as a QpWork of no iterations (each solve's work is this plus its
        iterations and refactorisations)."""
        self._works: dict[tuple[int, int], QpWork] = {}
        self._hessian_triu = hessian_triu
        """P's upper triangle as OSQP holds it (retune updates its values in place)."""
        self._solver = osqp.OSQP()
        self._solver.setup(
            hessian_triu,
            np.zeros(self.hessian.shape[0]),
            constraint,
            self.lower,
            self.upper,
            **osqp_options(s),
        )
        self._step_solver = extension_solver(self._solver)
        self._interrupted = interrupt_flag()
        self._iteration_cap: int | None = None

    def retune(self, model: MpcModel) -> None:
        """New weights (for the cascade's model also new dynamics) of the same sizes, between
        two solves of a real-time flight: the prediction, P and the q terms are built again and
        the solver is updated in place: OSQP by update(Px=...) when P's upper triangle keeps its
        sparsity (else it is set up again, its warm start lost), DAQP by update(H=...)."""
        if model.b.shape != self.model.b.shape:
            raise ValueError(f"retune: model inputs {model.b.shape}, not {self.model.b.shape}")
        self.model = model
        self._build_prediction()
        self._build_cost()
        if self._daqp is not None:
            self._daqp.update_hessian(self.hessian)
            return
        triu, held = sparse.csc_matrix(np.triu(self.hessian)), self._hessian_triu
        if np.array_equal(triu.indptr, held.indptr) and np.array_equal(triu.indices, held.indices):
            self._solver.update(Px=triu.data)
            self._hessian_triu = triu
        else:
            self._setup_solver()

    # ---- per step --------------------------------------------------------------------------
    def _gradient(
        self,
        x0: np.ndarray,
        u_prev: np.ndarray,
        reference: np.ndarray,
        disturbance: np.ndarray | None = None,
    ) -> np.ndarray:
        expected = (self.horizon + 1, self.n_states)
        if reference.shape != expected:
            raise ValueError(f"reference must have shape {expected}, got {reference.shape}")
        gradient = (
            self._gradient_x @ x0
            + self._gradient_const
            + self._gradient_u @ u_prev
            - self._gradient_map @ reference[1:].ravel()
        )
        if disturbance is None:
            return gradient
        if self.disturbance_lifted is None:
            raise ValueError("a disturbance was given, but the model has no disturbance input")
        return gradient + self._gradient_d @ disturbance

    def qp(
        self,
        x0: np.ndarray,
        u_prev: np.ndarray,
        reference: np.ndarray,
        disturbance: np.ndarray | None = None,
    ) -> QpMatrices:
        """The QP for state x0 (n,), last applied U u_prev (m,), reference rows (Np+1, n) and,
        for a model with a disturbance input, the disturbance d (d,) held over the horizon."""
        return QpMatrices(
            self.hessian,
            self._gradient(x0, u_prev, reference, disturbance),
            self.constraint,
            self.lower,
            self.upper,
        )

    def solve(
        self,
        x0: np.ndarray,
        u_prev: np.ndarray,
        reference: np.ndarray,
        t_s: float = float("nan"),
        disturbance: np.ndarray | None = None,
        max_iter: int | None = None,
    ) -> MpcPlan:
        """Solve for the input sequence; MpcSolveError if OSQP does not reach 'solved'.

        disturbance (d,): the estimate held over the horizon, for a model with a disturbance
        input (None: no disturbance term, the plain MPC). max_iter: cap this solve's
        iterations (a flight computer's `cap` policy); a solve the cap stops returns OSQP's
        last iterate, its best (None: the settings' max_iter, and 'solved' is required).
        Straight on OSQP's extension solver (see osqp_extension.py): the same update of q and
        the same solve as osqp.OSQP.update(q=...) and .solve(), without the wrapper's work.
        """
        gradient = self._gradient(x0, u_prev, reference, disturbance)
        if self._daqp is not None:
            return self._solve_daqp(gradient, t_s, x0, max_iter)
        solver = self._step_solver
        if solver.update_data_vec(gradient, None, None):
            raise MpcSolveError(f"OSQP refused the new linear cost at t = {t_s:.3f} s")
        if max_iter != self._iteration_cap:
            self._cap_iterations(max_iter)
        start_ns = time.perf_counter_ns()
        solver.solve()
        solve_ms = (time.perf_counter_ns() - start_ns) / NS_PER_MS
        info = solver.info
        if info.status_val == _INTERRUPTED or self._interrupted():  # osqp_extension.py
            signal.raise_signal(signal.SIGINT)  # again, now to the caller's own disposition
            if info.status_val == _INTERRUPTED:  # the caller ignores it: solve in full
                solver.solve()
                info = solver.info
        if info.status_val != _SOLVED and not (max_iter is not None and info.status_val in _CAPPED):
            raise MpcSolveError(
                f"OSQP status '{info.status}' after {info.iter} iterations "
                f"at t = {t_s:.3f} s, state {np.array2string(x0, precision=3)}"
            )
        # solution.x is a new array on every access, so the plan owns its inputs
        inputs = solver.solution.x.reshape(self.control_horizon, self.n_inputs)
        return MpcPlan(inputs, solve_ms, info.iter, self._work(info.iter, info.rho_updates))

    def _solve_daqp(
        self, gradient: np.ndarray, t_s: float, x0: np.ndarray, max_iter: int | None
    ) -> MpcPlan:
        """solve() on DAQP (settings.solver "daqp"): MpcSolveError unless DAQP solved, or the
        cap (max_iter) stopped it (then its last solution)."""
        if max_iter is not None and max_iter < 1:
            raise ValueError(f"max_iter must be >= 1, got {max_iter!r}")
        start_ns = time.perf_counter_ns()
        z, work, flag = self._daqp.solve(gradient, max_iter)
        iterations = work.iterations
        solve_ms = (time.perf_counter_ns() - start_ns) / NS_PER_MS
        capped = max_iter is not None and flag == DAQP_ITERATION_LIMIT_FLAG
        if flag not in DAQP_SOLVED_FLAGS and not capped:
            raise MpcSolveError(
                f"DAQP exit flag {flag} after {iterations} iterations at t = {t_s:.3f} s, "
                f"state {np.array2string(x0, precision=3)}"
            )
        inputs = z.reshape(self.control_horizon, self.n_inputs)
        return MpcPlan(inputs, solve_ms, iterations, work)

    def _work(self, iterations: int, factorisations: int) -> QpWork:
        """The QpWork of a solve, one object per (iterations, factorisations) (iterations
        come in multiples of check_termination: a few dozen objects, made once)."""
        key = (iterations, factorisations)
        work = self._works.get(key)
        if work is None:
            work = self._works[key] = self.qp_size.of_solve(iterations, factorisations)
        return work

    def _cap_iterations(self, max_iter: int | None) -> None:
        """Set the solver's iteration limit to max_iter (None: the settings' own)."""
        if max_iter is not None and max_iter < 1:
            raise ValueError(f"max_iter must be >= 1, got {max_iter!r}")
        settings = self._step_solver.get_settings()
        settings.max_iter = self.settings.max_iter if max_iter is None else max_iter
        self._step_solver.update_settings(settings)
        self._iteration_cap = max_iter

    def inputs_from(self, z: np.ndarray) -> np.ndarray:
        """The (Nc, m) input sequence of a decision vector z (a copy)."""
        return z.reshape(self.control_horizon, self.n_inputs).copy()

    def predict(
        self, x0: np.ndarray, inputs: np.ndarray, disturbance: np.ndarray | None = None
    ) -> np.ndarray:
        """States x_1..x_Np (Np, n) the model predicts from x0 under an (Nc, m) input sequence
        (and a held disturbance (d,), for a model with a disturbance input)."""
        predicted = self.free_x @ x0 + self.offset + self.lifted @ inputs.ravel()
        if disturbance is not None:
            if self.disturbance_lifted is None:
                raise ValueError("a disturbance was given, but the model has no disturbance input")
            predicted = predicted + self.disturbance_lifted @ disturbance
        return predicted.reshape(self.horizon, self.n_states)


def capped_solve(mpc: LinearMpc, max_iter: int | None, *args: Any) -> MpcPlan:
    """mpc.solve(*args), capped at max_iter iterations when given (the keyword only then: an
    MPC wrapped by code that knows only solve's own arguments, such as mpc_export's
    SolveRecorder, flies uncapped as before)."""
    if max_iter is None:
        return mpc.solve(*args)
    return mpc.solve(*args, max_iter=max_iter)


_SOLVED = int(osqp.SolverStatus.OSQP_SOLVED)
_CAPPED = frozenset(
    int(status)
    for status in (
        osqp.SolverStatus.OSQP_MAX_ITER_REACHED,
        osqp.SolverStatus.OSQP_SOLVED_INACCURATE,
    )
)
"""What a solve the cap stopped may end as: its iteration limit, or 'solved inaccurate' (OSQP
reports that at the limit when its iterate meets the looser inaccurate tolerances); its last
iterate is used either way."""
_INTERRUPTED = int(osqp.SolverStatus.OSQP_SIGINT)
"""OSQP catches SIGINT with its own handler while it solves, and may end the solve with this
status; raised again after the solve, the caller's disposition decides: KeyboardInterrupt under
Python's default, nothing where SIGINT is ignored (nohup, a background job)."""
