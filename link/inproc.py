"""The in-process transport: the controller object called directly, for fast batch work."""

from __future__ import annotations

import time

from quadcosim.controller.contract import Controller, ReferencePreview, VehicleState
from quadcosim.controller.mixer import Mixer
from quadcosim.link.transport import ActuatorOutput

NS_PER_MS = 1e6


class InProcessTransport:
    """Calls controller.update and the mixer in this process; times both as controller compute."""

    name = "inproc"

    def __init__(self, controller: Controller, mixer: Mixer) -> None:
        self.controller = controller
        self.mixer = mixer
        self.preview_steps = controller.preview_steps

    def start(self) -> None:
        self.controller.reset()

    def exchange(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> ActuatorOutput:
        start_ns = time.perf_counter_ns()
        command = self.controller.update(t_s, state, preview)
        rotor_thrusts = self.mixer.rotor_thrusts(command.thrust_torque)
        elapsed_ms = (time.perf_counter_ns() - start_ns) / NS_PER_MS
        return ActuatorOutput(rotor_thrusts, command, elapsed_ms)

    def close(self) -> None:
        pass
