"""Controller C: cascade PID-MPC — the MPC outer loop commands thrust and attitude, the PID
attitude loop tracks them.

Outer loop: MPC solved every step on the 12-state model with the inner loop closed
(mpc_models.cascade_model), same horizons and weights as the full MPC; its first input gives the
total thrust U1 and the commanded roll, pitch and yaw. Inner loop: controller A's attitude loop
turns the commanded angles into the torques U2..U4.
"""

from __future__ import annotations

import math

import numpy as np

from quadcosim.contract import Command, ReferencePreview, VehicleState
from quadcosim.controller.attitude import AttitudeLoop
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.mpc_controller import MpcChannel
from quadcosim.controller.mpc_models import cascade_model


class CascadeController:
    """Cascade PID-MPC (C)."""

    name = "cascade"

    def __init__(self, config: ControllerConfig) -> None:
        self.preview_steps = config.preview_steps
        self.channel = MpcChannel(config, cascade_model(config))
        self.attitude = AttitudeLoop(config.attitude, config.vehicle)

    def reset(self) -> None:
        self.channel.reset()

    def update(self, t_s: float, state: VehicleState, reference: ReferencePreview) -> Command:
        plan = self.channel.plan(t_s, state, reference)
        thrust, roll, pitch, yaw = plan.inputs[0].tolist()
        u2, u3, u4 = self.attitude.torques(
            (roll, pitch, yaw), state.euler_rad.tolist(), state.body_rates_rad_s.tolist()
        )
        return Command(np.array([thrust, u2, u3, u4]), math.nan, True, plan.solve_ms)
