"""Controller B: pure MPC, solved every step, tracking the full reference state; with
offset_free, mpc-of: the same MPC with the disturbance model and observer (offset_free.py)."""

from __future__ import annotations

import math

import numpy as np

from quadcosim.contract import Command, ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.linear_model import reference_states, state_vector
from quadcosim.controller.mpc import LinearMpc, MpcModel, MpcPlan, capped_solve
from quadcosim.controller.mpc_models import full_model
from quadcosim.controller.offset_free import OffsetFreeChannel
from quadcosim.registry import OFFSET_FREE_SUFFIX
from quadcosim.timing.work import NO_KERNELS, StepWork


class MpcChannel:
    """An MPC as a channel: plans for a state and reference, keeps its last input.

    model: the prediction model (default: the full 12-state hover model of B and D).
    """

    def __init__(self, config: ControllerConfig, model: MpcModel | None = None) -> None:
        self.config = config
        self.mpc = LinearMpc(full_model(config) if model is None else model, config.mpc)
        self.last_input = self.mpc.equilibrium_input.copy()
        self.step_kernels = (NO_KERNELS, NO_KERNELS)
        """The fixed-cost work of every step, solved or not, when the step's input fits the
        rotors and when it saturates them (OffsetFreeChannel: its observer and mixer)."""

    def retune(self, config: ControllerConfig, model: MpcModel) -> None:
        """New MPC weights in flight (controller/retune.py): `model` is the channel's model
        built from `config` (LinearMpc.retune)."""
        self.config = config
        self.mpc.retune(model)

    @property
    def mixer_saturated(self) -> bool:
        """Whether this step's input saturated the channel's mixer (none here)."""
        return False

    def reset(self) -> None:
        self.mpc.reset()
        self.last_input = self.mpc.equilibrium_input.copy()

    planned_estimate = None
    """The disturbance estimate the last plan was solved with (OffsetFreeChannel's; none
    here)."""

    def plan(
        self,
        t_s: float,
        state: VehicleState,
        reference: ReferencePreview,
        max_iter: int | None = None,
    ) -> MpcPlan:
        """Solve the QP for this step (increments relative to the channel's last input);
        max_iter caps the solve's iterations (LinearMpc.solve)."""
        ref = reference_states(
            reference, self.config.vehicle.gravity_m_s2, self.config.control_period_s
        )
        plan = capped_solve(self.mpc, max_iter, state_vector(state), self.last_input, ref, t_s)
        self.last_input = plan.inputs[0]
        return plan

    def note_applied(self, inputs: np.ndarray) -> None:
        """This step applied `inputs` (m,) from a stored plan: the next plan's first increment
        is taken from them."""
        self.last_input = inputs

    def retarget(self, inputs: np.ndarray) -> np.ndarray:
        """A stored plan's input as it is (OffsetFreeChannel moves it with its estimate)."""
        return inputs

    def observe(self, state: VehicleState) -> None:
        """Nothing to estimate (OffsetFreeChannel's observer step; the channels share a shape)."""

    def applied(self, inputs: np.ndarray) -> None:
        """Nothing to estimate (OffsetFreeChannel tells its observer)."""


def mpc_channel(
    config: ControllerConfig, model: MpcModel, offset_free: bool
) -> MpcChannel | OffsetFreeChannel:
    """The MPC channel of a controller on `model`: the offset-free one (mpc-of, cascade-of,
    parallel-of: docs/controllers.md, "Offset-free MPC") or the paper's plain MPC."""
    return OffsetFreeChannel(config, model) if offset_free else MpcChannel(config, model)


def plan_every_step(
    channel: MpcChannel | OffsetFreeChannel,
    t_s: float,
    state: VehicleState,
    reference: ReferencePreview,
    max_iter: int | None = None,
) -> MpcPlan:
    """This step's plan of a channel solved every step (B, C): observe the state, then plan
    (max_iter: LinearMpc.solve's cap)."""
    channel.observe(state)
    return channel.plan(t_s, state, reference, max_iter)


def controller_name(paper_name: str, offset_free: bool) -> str:
    """The registry name of a paper controller, or of its offset-free variant."""
    return paper_name + OFFSET_FREE_SUFFIX if offset_free else paper_name


class MpcController:
    """Pure MPC (B); offset_free: mpc-of, the offset-free MPC on the same model and weights."""

    name = "mpc"

    def __init__(self, config: ControllerConfig, offset_free: bool = False) -> None:
        self.preview_steps = config.preview_steps
        self.name = controller_name(MpcController.name, offset_free)
        self.channel = mpc_channel(config, full_model(config), offset_free)
        plan = self.channel.mpc.plan_kernels
        self._kernels = tuple(kernels + plan for kernels in self.channel.step_kernels)
        self.step_work = StepWork()
        """The work of the last update (timing.work; the mixer after it is not in it)."""

    def reset(self) -> None:
        self.channel.reset()

    def update(self, t_s: float, state: VehicleState, reference: ReferencePreview) -> Command:
        plan = plan_every_step(self.channel, t_s, state, reference)
        self.channel.applied(plan.inputs[0])
        self.step_work = StepWork(self._kernels[self.channel.mixer_saturated], plan.work)
        return Command(plan.inputs[0].copy(), math.nan, True, plan.solve_ms)
