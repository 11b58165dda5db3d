"""The in-process transport: the controller object called directly, for fast batch work."""

from __future__ import annotations

import math

from quadcosim.contract import ActuatorOutput, Controller, ReferencePreview, VehicleState
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.step import timed_step
from quadcosim.registry import INPROC
from quadcosim.scenarios.flight.link_model import ImpairedLink, LinkModel, RecordedLink


class InProcessTransport:
    """Calls the controller and the mixer in this process; times both as controller compute.

    `link` (scenarios/flight/link_model.py) delays, jitters and loses the commands in whole steps,
    seeded, or replays a flight's recorded link (RecordedLink); None or an unimpaired
    LinkModel: each command acts on the step it was computed for.
    start() resets the controller and the link, so one transport may fly many flights; `link`
    may be replaced between them.
    """

    name = INPROC

    def __init__(
        self, controller: Controller, mixer: Mixer, link: LinkModel | RecordedLink | None = None
    ) -> None:
        self.controller = controller
        self.mixer = mixer
        self.preview_steps = controller.preview_steps
        self.link = link
        self._impaired: ImpairedLink | None = None

    @property
    def response_ms(self) -> float:
        """Every command's response time [ms]: 0 (it acts at the instant its state was
        sampled) unless an impaired link delays it (then not recorded: NaN)."""
        link = self.link
        return math.nan if link is not None and link.impaired else 0.0

    def start(self) -> None:
        self.controller.reset()
        link = self.link
        self._impaired = ImpairedLink(link) if link is not None and link.impaired else None

    def exchange(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> ActuatorOutput:
        impaired = self._impaired
        if impaired is not None and not impaired.model.computes(step):
            return impaired.step(step, None)  # the recorded controller skipped this state
        output = timed_step(self.controller, self.mixer, t_s, state, preview)
        if impaired is None:
            return output
        return impaired.step(step, output)

    def close(self) -> None:
        pass
