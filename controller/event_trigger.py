"""Event-triggered MPC: re-solve only when the tracking error says so, else replay the plan shifted.

Rule (docs/controllers.md), at step k with the last solve at step j:
    solve  <=>  no plan yet
            or  k - j >= Nc                          (stored sequence exhausted)
            or  |e_k| > delta + sigma * |e_j|        (tracking error above the threshold)
where e = p_ref - p is the 3-D position tracking error, delta = 0.050 m the static part of the
threshold and sigma = 0.150 its dynamic part, which scales with the error the current plan was
solved at. Otherwise the MPC output is the stored input U_{k-j} of the plan.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from quadcosim.controller.config import EventTriggerSettings

if TYPE_CHECKING:  # the plans' type only: a PID process (retune.py imports this) loads no OSQP
    from quadcosim.controller.mpc import MpcPlan


class EventTrigger:
    """Holds the last plan and decides, step by step, whether to solve again."""

    def __init__(self, settings: EventTriggerSettings, control_horizon: int) -> None:
        self.set_threshold(settings)
        self.control_horizon = control_horizon
        self.reset()

    def set_threshold(self, settings: EventTriggerSettings) -> None:
        """delta [m] and sigma [-] from `settings` (a real-time flight may change them: the
        next step's check uses them; the stored plan and its error at solve are kept)."""
        self.delta_m = settings.delta_m
        self.sigma = settings.sigma

    def reset(self) -> None:
        self.plan: MpcPlan | None = None
        self.age_steps = 0
        self.error_at_solve_m = math.inf
        self.solves = 0
        self.steps = 0

    def threshold_m(self) -> float:
        """delta + sigma * |e_j| [m] for the stored plan."""
        return self.delta_m + self.sigma * self.error_at_solve_m

    def should_solve(self, tracking_error_m: float) -> bool:
        """Whether step k needs a new solve (call once per step, before `store` or `replay`)."""
        self.steps += 1
        if self.plan is None or self.age_steps >= self.control_horizon:
            return True
        return tracking_error_m > self.threshold_m()

    def store(self, plan: MpcPlan, tracking_error_m: float) -> np.ndarray:
        """Keep a plan solved this step at tracking error |e_k| [m]; returns its first input."""
        self.plan = plan
        self.age_steps = 1
        self.error_at_solve_m = tracking_error_m
        self.solves += 1
        return plan.inputs[0]

    def replay(self) -> np.ndarray:
        """The stored plan's input for this step, shifted by the steps since it was solved."""
        assert self.plan is not None
        u = self.plan.inputs[self.age_steps]
        self.age_steps += 1
        return u

    def adopt(self, plan: MpcPlan, tracking_error_m: float) -> None:
        """Keep a plan an asynchronous MPC task solved from a state at tracking error |e_j| [m]
        (a flight computer's async MPC); replay_at then picks its inputs by their age."""
        self.plan = plan
        self.age_steps = 0
        self.error_at_solve_m = tracking_error_m
        self.solves += 1

    def replay_at(self, age_steps: int) -> np.ndarray:
        """The stored plan's input `age_steps` control steps after the state it was solved from
        (its last input past its end); the next should_solve sees the age after this step."""
        assert self.plan is not None
        inputs = self.plan.inputs
        self.age_steps = age_steps + 1
        return inputs[min(age_steps, len(inputs) - 1)]

    @property
    def trigger_rate(self) -> float:
        return self.solves / self.steps if self.steps else 0.0
