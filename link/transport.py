"""The transport contract: how the simulation loop reaches a controller (in-process or over UDP)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from quadcosim.controller.contract import Command, ReferencePreview, VehicleState


@dataclass(frozen=True, slots=True)
class ActuatorOutput:
    """What comes back for one step.

    rotor_thrusts_n: (4,) f1..f4 [N] as the flight controller commanded them (its mixer's output);
    command: the controller's U1..U4 and diagnostics; controller_ms: the controller's compute time
    for this step, measured where it ran [ms].
    """

    rotor_thrusts_n: np.ndarray
    command: Command
    controller_ms: float


class Transport(Protocol):
    """One implementation per way of reaching the controller: inproc, lockstep, realtime."""

    name: str
    preview_steps: int
    """Reference rows the controller needs each step (current step first)."""

    def start(self) -> None:
        """Open sockets / start processes. Never done in __init__."""

    def exchange(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> ActuatorOutput:
        """Deliver the state of step `step` (time t_s [s]) and return the command to apply."""

    def close(self) -> None:
        """Release everything start() acquired; safe to call twice."""
