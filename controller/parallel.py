"""Controller D: parallel cooperative PID-MPC, u = alpha u_mpc + (1 - alpha) u_pid (paper eq. 2).

The MPC channel is event-triggered (event_trigger.py); alpha and the PID gain increments come
from the fuzzy module; the PID channel is controller A's PID, fed the same state and reference.
"""

from __future__ import annotations

import math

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
        self.pid = PidController(config, fuzzy)
        self.mpc = MpcChannel(config)
        self.trigger = EventTrigger(config.trigger, config.mpc.control_horizon_steps)

    def reset(self) -> None:
        self.pid.reset()
        self.mpc.reset()
        self.trigger.reset()

    def update(self, t_s: float, state: VehicleState, reference: ReferencePreview) -> Command:
        u_pid = self.pid.thrust_torque(t_s, state, reference)
        error, error_rate = self.pid.last_error()
        error_norm_m = math.sqrt(error[0] * error[0] + error[1] * error[1] + error[2] * error[2])
        triggered = self.trigger.should_solve(error_norm_m)
        solve_ms = 0.0
        if triggered:
            plan = self.mpc.plan(t_s, state, reference)
            u_mpc = self.trigger.store(plan, error_norm_m)
            solve_ms = plan.solve_ms
        else:
            u_mpc = self.trigger.replay()
            self.mpc.note_applied(u_mpc)
        alpha = self.fusion_weight(error, error_rate, error_norm_m)
        u = alpha * u_mpc + (1.0 - alpha) * u_pid
        return Command(
            u,
            alpha=alpha,
            mpc_triggered=triggered,
            mpc_solve_ms=solve_ms,
            gains=self.pid.mean_gains(),
        )

    def fusion_weight(
        self, error_m: list[float], error_rate_m_s: list[float], error_norm_m: float
    ) -> float:
        """alpha in [0, 1] from |e| [m] and d|e|/dt = (e . e_dot) / |e| [m/s] (0 at |e| = 0)."""
        e, rate = error_m, error_rate_m_s
        norm_rate = (
            (e[0] * rate[0] + e[1] * rate[1] + e[2] * rate[2]) / error_norm_m
            if error_norm_m > 0.0
            else 0.0
        )
        return float(self.fuzzy.lookup_error(error_norm_m, norm_rate).alpha)
