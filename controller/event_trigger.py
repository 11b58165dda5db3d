"""Event-triggered MPC: re-solve only when the plan no longer fits, else replay it shifted.

Rule (docs/controllers.md), at step k with the last solve at step j and its plan:
    solve  <=>  no plan yet
            or  k - j >= Nc                                   (stored sequence exhausted)
            or  |p_k - p_hat(k | j)| > sigma * |e_k| + delta  (plan deviation too large)
where p_k is the measured position, p_hat(k | j) the position the plan predicted for step k,
e_k = p_ref,k - p_k the tracking error, delta = 0.050 m the static part and sigma = 0.150 the
dynamic (relative) part of the threshold (the mixed absolute/relative trigger of
event-triggered control). Otherwise the MPC output is the stored input U_{k-j} of the plan.
"""

from __future__ import annotations

import math

import numpy as np

from quadcosim.controller.config import EventTriggerSettings
from quadcosim.controller.linear_model import POSITION_ROWS
from quadcosim.controller.mpc import MpcPlan


class EventTrigger:
    """Holds the last plan and decides, step by step, whether to solve again."""

    def __init__(self, settings: EventTriggerSettings, control_horizon: int) -> None:
        self.delta_m = settings.delta_m
        self.sigma = settings.sigma
        self.control_horizon = control_horizon
        self.reset()

    def reset(self) -> None:
        self.plan: MpcPlan | None = None
        self.age_steps = 0
        self.solves = 0
        self.steps = 0

    def threshold_m(self, tracking_error_m: float) -> float:
        return self.sigma * tracking_error_m + self.delta_m

    def deviation_m(self, position_m: np.ndarray) -> float:
        """|p_k - p_hat(k | j)| for the stored plan at its current age (inf without a plan)."""
        if self.plan is None or self.age_steps < 1:
            return math.inf
        px, py, pz = self._predicted_positions[self.age_steps - 1]
        x, y, z = position_m.tolist()
        return math.sqrt((x - px) ** 2 + (y - py) ** 2 + (z - pz) ** 2)

    def should_solve(self, position_m: np.ndarray, tracking_error_m: float) -> bool:
        """Whether step k needs a new solve (call once per step, before `store` or `replay`)."""
        self.steps += 1
        if self.plan is None or self.age_steps >= self.control_horizon:
            return True
        return self.deviation_m(position_m) > self.threshold_m(tracking_error_m)

    def store(self, plan: MpcPlan) -> np.ndarray:
        """Keep a fresh plan (solved this step) and return its first input."""
        self.plan = plan
        self._predicted_positions = plan.predicted[:, list(POSITION_ROWS)].tolist()
        self.age_steps = 1
        self.solves += 1
        return plan.inputs[0]

    def replay(self) -> np.ndarray:
        """The stored plan's input for this step, shifted by the steps since it was solved."""
        assert self.plan is not None
        u = self.plan.inputs[self.age_steps]
        self.age_steps += 1
        return u

    @property
    def trigger_rate(self) -> float:
        return self.solves / self.steps if self.steps else 0.0
