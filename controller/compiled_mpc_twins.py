"""The compiled twins of the controllers with an MPC (c/compiled_controllers.c): the parallel
controller between solves (CompiledParallel: its PID channel as compiled_twins.CompiledPid, its
event trigger and MPC channel; the steps that solve the MPC are Python's), and the pure MPC and
the cascade (CompiledMpc): every step solves its QP, Python plans with OSQP exactly as the
controller does (plan_every_step) and the C finishes the step; the solve stays Python's."""

from __future__ import annotations

import ctypes
from typing import TYPE_CHECKING

import numpy as np

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.controller.cascade import CascadeController
from quadcosim.controller.compiled_structs import (
    D3,
    KIND_CASCADE,
    KIND_MPC,
    MpcChannelState,
    PidParams,
    PidState,
)
from quadcosim.controller.compiled_twins import CompiledPid
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.mpc_controller import MpcChannel, MpcController, plan_every_step
from quadcosim.controller.parallel import ParallelController

if TYPE_CHECKING:
    from quadcosim.controller.mpc import MpcPlan


class CompiledParallel(CompiledPid):
    """The compiled twin of a ParallelController (its plain MPC channel, not parallel-of's): its
    PID channel as CompiledPid, and its event trigger and MPC channel between solves."""

    def __init__(self, library: ctypes.CDLL, controller: ParallelController, mixer: Mixer) -> None:
        super().__init__(library, controller.pid, mixer)
        self.parallel_controller = controller
        trigger = controller.trigger
        self.parallel = MpcChannelState(
            control_horizon=trigger.control_horizon, delta_m=trigger.delta_m, sigma=trigger.sigma
        )
        self._plan_inputs: np.ndarray | None = None
        """The stored plan's inputs the C reads (kept alive here)."""
        self.first_input = np.zeros(4)
        """The last solve's first input U1..U4 (solve), which the C blends."""
        self.last_plan: MpcPlan | None = None
        """The last solve's plan (its work prices a flight computer's MPC task)."""

    def load(self) -> None:
        super().load()
        trigger, parallel = self.parallel_controller.trigger, self.parallel
        plan = trigger.plan
        parallel.has_plan = int(plan is not None)
        if plan is not None:
            self._plan_inputs = np.ascontiguousarray(plan.inputs, dtype=np.float64)
            parallel.plan_inputs = self._plan_inputs.ctypes.data
            parallel.plan_rows = len(self._plan_inputs)
        parallel.age_steps, parallel.steps = trigger.age_steps, trigger.steps
        parallel.error_at_solve_m = trigger.error_at_solve_m
        parallel.last_row = -1

    def store(self) -> None:
        super().store()
        trigger, parallel = self.parallel_controller.trigger, self.parallel
        trigger.age_steps, trigger.steps = parallel.age_steps, parallel.steps
        self._note_replayed()

    def _note_replayed(self) -> None:
        """The channel's last input, after steps that replayed the plan (note_applied)."""
        controller, parallel = self.parallel_controller, self.parallel
        if parallel.last_row >= 0:
            controller.mpc.note_applied(controller.trigger.plan.inputs[parallel.last_row])
            parallel.last_row = -1

    def solve(
        self,
        t_s: float,
        state: VehicleState,
        reference: ReferencePreview,
        max_iter: int | None = None,
    ) -> float:
        """The MPC's part of a step whose trigger fired (the chunk stopped at it: the PID
        channel's part is done in C), as ParallelController.update does it: observe, plan
        (OSQP; max_iter: a flight computer's `cap`), store the plan in the trigger, which the C
        then replays. Returns the solve's time [ms]; the plan's first input is
        `first_input`."""
        self._note_replayed()
        controller, parallel = self.parallel_controller, self.parallel
        mpc, trigger = controller.mpc, controller.trigger
        mpc.observe(state)
        plan = self.last_plan = mpc.plan(t_s, state, reference, max_iter)
        self.first_input = np.ascontiguousarray(trigger.store(plan, parallel.pending_error_m))
        self._plan_inputs = np.ascontiguousarray(plan.inputs, dtype=np.float64)
        parallel.plan_inputs = self._plan_inputs.ctypes.data
        parallel.plan_rows = len(self._plan_inputs)
        parallel.has_plan = 1
        parallel.age_steps = trigger.age_steps
        parallel.error_at_solve_m = trigger.error_at_solve_m
        return plan.solve_ms


def compiled_parallel(
    library: ctypes.CDLL, controller: object, mixer: Mixer
) -> CompiledParallel | None:
    """The compiled twin of a parallel controller with the paper's MPC channel; None for any
    other controller."""
    if type(controller) is ParallelController and type(controller.mpc) is MpcChannel:
        return CompiledParallel(library, controller, mixer)
    return None


class CompiledMpc:
    """The compiled twin of an MpcController or a CascadeController with the paper's MPC
    channel (not the offset-free one): the constants the C needs (the mixer's; the cascade's
    attitude loop), and `solve()`, the step's plan."""

    def __init__(
        self, library: ctypes.CDLL, controller: MpcController | CascadeController, mixer: Mixer
    ) -> None:
        self.library = library
        self.controller = controller
        config = controller.channel.config
        params = PidParams(
            control_period_s=config.control_period_s,
            arm_length_m=mixer.arm_length_m,
            torque_coeff_m=mixer.torque_coeff_m,
            max_rotor_thrust_n=mixer.max_rotor_thrust_n,
        )
        if isinstance(controller, CascadeController):
            inner = controller.attitude
            params.inertia = D3(*inner.inertia)
            params.attitude_kp, params.attitude_kd = D3(*inner.kp), D3(*inner.kd)
        self.params = params
        self.state = PidState()
        """No PID: the C's PID state, unused."""
        kind = KIND_CASCADE if isinstance(controller, CascadeController) else KIND_MPC
        self.parallel = MpcChannelState(kind=kind)
        self.first_input = np.zeros(4)
        """The last solve's first input (U1..U4, or thrust, roll, pitch, yaw), which the C
        finishes the step with."""

    def load(self) -> None:
        """Nothing moves between chunks: the channel is Python's, solved every step."""

    def store(self) -> None:
        """Nothing moves between chunks (see load)."""

    def solve(self, t_s: float, state: VehicleState, reference: ReferencePreview) -> float:
        """This step's plan, as the controller's update makes it (OSQP); its first input in
        `first_input`, the solve's time [ms] returned."""
        plan = plan_every_step(self.controller.channel, t_s, state, reference)
        self.first_input = np.ascontiguousarray(plan.inputs[0], dtype=np.float64)
        return plan.solve_ms


def compiled_mpc(library: ctypes.CDLL, controller: object, mixer: Mixer) -> CompiledMpc | None:
    """The compiled twin of a pure MPC or cascade controller with the paper's MPC channel;
    None for any other controller."""
    if type(controller) in (MpcController, CascadeController):
        if type(controller.channel) is MpcChannel:
            return CompiledMpc(library, controller, mixer)
    return None
