"""The in-process transport: the controller object called directly, for fast batch work."""

from __future__ import annotations

from quadcosim.contract import ActuatorOutput, Controller, ReferencePreview, VehicleState
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.step import timed_step
from quadcosim.registry import INPROC


class InProcessTransport:
    """Calls the controller and the mixer in this process; times both as controller compute."""

    name = INPROC

    def __init__(self, controller: Controller, mixer: Mixer) -> None:
        self.controller = controller
        self.mixer = mixer
        self.preview_steps = controller.preview_steps

    def start(self) -> None:
        self.controller.reset()

    def exchange(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> ActuatorOutput:
        return timed_step(self.controller, self.mixer, t_s, state, preview)

    def close(self) -> None:
        pass
