"""Controller C: cascade PID-MPC — the MPC outer loop commands thrust and attitude, the PID
attitude loop tracks them.

Outer loop: MPC solved every step on the 12-state model with the inner loop closed
(mpc_models.cascade_model), same horizons and weights as the full MPC; its first input gives the
total thrust U1 and the commanded roll, pitch and yaw. Inner loop: controller A's attitude loop
turns the commanded angles into the torques U2..U4. With offset_free (cascade-of) the outer MPC
is the offset-free one (offset_free.py) on the same model and weights.
"""

from __future__ import annotations

import math

import numpy as np

from quadcosim.contract import Command, ReferencePreview, VehicleState
from quadcosim.controller.attitude import AttitudeLoop
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.mpc_controller import controller_name, mpc_channel, plan_every_step
from quadcosim.controller.mpc_models import cascade_model
from quadcosim.timing.work import KernelWork, StepWork


class CascadeController:
    """Cascade PID-MPC (C); offset_free: cascade-of, its outer MPC offset-free.

    The offset-free observer measures with U1..U4 as sent (the thrust and the attitude loop's
    torques)."""

    name = "cascade"

    def __init__(self, config: ControllerConfig, offset_free: bool = False) -> None:
        self.preview_steps = config.preview_steps
        self.name = controller_name(CascadeController.name, offset_free)
        self.channel = mpc_channel(config, cascade_model(config), offset_free)
        self.attitude = AttitudeLoop(config.attitude, config.vehicle)
        plan = self.channel.mpc.plan_kernels + KernelWork(attitude_loop=1)
        self._kernels = tuple(kernels + plan for kernels in self.channel.step_kernels)
        self.step_work = StepWork()
        """The work of the last update (timing.work; the mixer after it is not in it)."""

    def reset(self) -> None:
        self.channel.reset()

    def update(self, t_s: float, state: VehicleState, reference: ReferencePreview) -> Command:
        channel = self.channel
        plan = plan_every_step(channel, t_s, state, reference)
        thrust, roll, pitch, yaw = plan.inputs[0].tolist()
        u2, u3, u4 = self.attitude.torques(
            (roll, pitch, yaw), state.euler_rad.tolist(), state.body_rates_rad_s.tolist()
        )
        u = np.array([thrust, u2, u3, u4])
        channel.applied(u)
        self.step_work = StepWork(self._kernels[channel.mixer_saturated], plan.work)
        return Command(u, math.nan, True, plan.solve_ms)
