"""Controller D: parallel cooperative PID-MPC, u = alpha u_mpc + (1 - alpha) u_pid (paper eq. 2).

The MPC channel is event-triggered (event_trigger.py); alpha and the PID gain increments come
from the fuzzy module; the PID channel is controller A's PID, fed the same state and reference.
"""

from __future__ import annotations

import numpy as np

from quadcosim.contract import Command, ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.event_trigger import EventTrigger
from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.controller.mpc_controller import MpcChannel
from quadcosim.controller.pid_controller import PidController


class ParallelController:
    """Parallel cooperative PID-MPC (D)."""

    name = "parallel"

    def __init__(self, config: ControllerConfig, fuzzy: FuzzyTable) -> None:
        self.preview_steps = config.preview_steps
        self.fuzzy = fuzzy
        self.pid = PidController(config, fuzzy, fusion_weight=True)
        self.mpc = MpcChannel(config)
        self.trigger = EventTrigger(config.trigger, config.mpc.control_horizon_steps)

    def reset(self) -> None:
        self.pid.reset()
        self.mpc.reset()
        self.trigger.reset()

    def update(self, t_s: float, state: VehicleState, reference: ReferencePreview) -> Command:
        p1, p2, p3, p4 = self.pid.thrust_torque(t_s, state, reference)
        error_norm_m, alpha = self.pid.error_norm_m(), self.pid.fusion_weight()
        triggered = self.trigger.should_solve(error_norm_m)
        if triggered:
            plan = self.mpc.plan(t_s, state, reference)
            u_mpc = self.trigger.store(plan, error_norm_m)
            solve_ms = plan.solve_ms
        else:
            u_mpc = self.trigger.replay()
            self.mpc.note_applied(u_mpc)
            solve_ms = 0.0
        m1, m2, m3, m4 = u_mpc.tolist()  # the blend over floats, the same arithmetic per U_i
        keep = 1.0 - alpha
        u = np.array(
            [
                alpha * m1 + keep * p1,
                alpha * m2 + keep * p2,
                alpha * m3 + keep * p3,
                alpha * m4 + keep * p4,
            ]
        )
        return Command(u, alpha, triggered, solve_ms, self.pid.mean_gains())
