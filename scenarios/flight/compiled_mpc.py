"""The pure MPC and the cascade in compiled form (c/compiled_step.c): every step solves its QP,
so every step stops the chunk before anything is computed, Python plans with OSQP exactly as
the controller does (controller/mpc_controller.py plan_every_step), and the C finishes the
step: the plan's first input as it is (mpc), or its thrust and the attitude loop's torques for
its roll, pitch and yaw (cascade), then the mixer, the record and the plant. The compiled step
takes the loop around the solve out of Python; the solve stays Python's."""

from __future__ import annotations

import ctypes

import numpy as np

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.controller.cascade import CascadeController
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.mpc_controller import MpcChannel, MpcController, plan_every_step
from quadcosim.scenarios.flight.compiled_types import (
    D3,
    KIND_CASCADE,
    KIND_MPC,
    MpcChannelState,
    PidParams,
    PidState,
)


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
