"""Controller D: parallel cooperative PID-MPC, u = alpha u_mpc + (1 - alpha) u_pid (paper eq. 2).

The MPC channel is event-triggered (event_trigger.py); alpha and the PID gain increments come
from the fuzzy module; the PID channel is controller A's PID, fed the same state and reference.
With offset_free (parallel-of) the MPC channel is the offset-free MPC of mpc-of
(offset_free.py): its observer runs every step, solved or replayed, on the blended input the
plant gets (docs/controllers.md, "Offset-free MPC", for why not on the channel's own output), and
a replayed input moves with the estimate's change since its plan was solved.
"""

from __future__ import annotations

import numpy as np

from quadcosim.contract import Command, ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.event_trigger import EventTrigger
from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.controller.mpc_controller import controller_name, mpc_channel
from quadcosim.controller.mpc_models import full_model
from quadcosim.controller.pid_controller import PidController
from quadcosim.timing.work import KernelWork, StepWork


def blend(alpha: float, u_mpc: np.ndarray, u_pid: tuple[float, float, float, float]) -> np.ndarray:
    """u = alpha u_mpc + (1 - alpha) u_pid (4,), U1 [N], U2..U4 [N m] (paper eq. 2), over
    floats: the same arithmetic for each U_i."""
    m1, m2, m3, m4 = u_mpc.tolist()
    p1, p2, p3, p4 = u_pid
    keep = 1.0 - alpha
    return np.array(
        [
            alpha * m1 + keep * p1,
            alpha * m2 + keep * p2,
            alpha * m3 + keep * p3,
            alpha * m4 + keep * p4,
        ]
    )


class ParallelController:
    """Parallel cooperative PID-MPC (D); offset_free: parallel-of, its MPC channel offset-free."""

    name = "parallel"

    def __init__(
        self, config: ControllerConfig, fuzzy: FuzzyTable, offset_free: bool = False
    ) -> None:
        self.preview_steps = config.preview_steps
        self.fuzzy = fuzzy
        self.pid = PidController(config, fuzzy, fusion_weight=True)
        self.name = controller_name(ParallelController.name, offset_free)
        self.mpc = mpc_channel(config, full_model(config), offset_free)
        self.trigger = EventTrigger(config.trigger, config.mpc.control_horizon_steps)
        pid = self.pid.kernels + KernelWork(trigger_blend=1)
        every_step = tuple(pid + kernels for kernels in self.mpc.step_kernels)
        self._replayed = tuple(StepWork(kernels) for kernels in every_step)
        self._solved_kernels = tuple(k + self.mpc.mpc.plan_kernels for k in every_step)
        self.step_work = self._replayed[0]
        """The work of the last update (timing.work; the mixer after it is not in it)."""

    def reset(self) -> None:
        self.pid.reset()
        self.mpc.reset()
        self.trigger.reset()

    def update(self, t_s: float, state: VehicleState, reference: ReferencePreview) -> Command:
        p1, p2, p3, p4 = self.pid.thrust_torque(t_s, state, reference)
        error_norm_m, alpha = self.pid.error_norm_m(), self.pid.fusion_weight()
        triggered = self.trigger.should_solve(error_norm_m)
        mpc = self.mpc
        mpc.observe(state)
        if triggered:
            plan = mpc.plan(t_s, state, reference)
            u_mpc = self.trigger.store(plan, error_norm_m)
            solve_ms = plan.solve_ms
        else:
            u_mpc = mpc.retarget(self.trigger.replay())
            mpc.note_applied(u_mpc)
            solve_ms = 0.0
        u = blend(alpha, u_mpc, (p1, p2, p3, p4))
        mpc.applied(u)
        saturated = mpc.mixer_saturated
        self.step_work = (
            StepWork(self._solved_kernels[saturated], plan.work)
            if triggered
            else self._replayed[saturated]
        )
        return Command(u, alpha, triggered, solve_ms, self.pid.mean_gains())
