"""The in-process transport on a modelled flight computer: the controller's tasks run by the
executive (timing/executive.py), each command reaching the plant at the first point of the
flight computer's grid at or after its modelled completion."""

from __future__ import annotations

from typing import Any

from quadcosim.contract import (
    ActuatorOutput,
    Controller,
    ReferencePreview,
    TimedOutput,
    VehicleState,
)
from quadcosim.controller.deployed_executive import deployed_executive
from quadcosim.controller.mixer import Mixer
from quadcosim.errors import InputError
from quadcosim.registry import INPROC
from quadcosim.timing.deployment import Deployment
from quadcosim.timing.executive import Timeline
from quadcosim.timing.programs import Sample
from quadcosim.vehicle import VehicleParams


class TimedInProcessTransport:
    """The controller in this process on flight computer `computer` (a TimedTransport,
    quadcosim/contract.py): the loop steps the plant `grid_steps` times a control period and
    takes each period's TimedOutput. Before the first command the motors hold the hover
    thrust of `vehicle` (the controller's nominal model). start() resets the controller and
    the executive, so one transport may fly many flights."""

    name = INPROC

    def __init__(
        self,
        controller: Controller,
        mixer: Mixer,
        computer: Deployment,
        control_period_s: float,
        vehicle: VehicleParams,
    ) -> None:
        self.executive = deployed_executive(controller, mixer, computer, control_period_s, vehicle)
        self.preview_steps = controller.preview_steps
        self.grid_steps = self.executive.grid_steps
        self.compiled: Any = None
        """The compiled step flying this flight (scenarios/flight/compiled_timed.py sets it):
        its tallies go to the executive before a report."""

    def start(self) -> None:
        self.executive.reset()
        self.compiled = None

    def exchange_timed(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> TimedOutput:
        return self.executive.period(Sample(step, t_s, state, preview))

    def resume(self, offset: int, state: VehicleState) -> TimedOutput:
        return self.executive.resume(offset, state)

    def exchange(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> ActuatorOutput:
        """The command in effect at the period's end (the Transport protocol's form; a loop
        that steps the plant once a period cannot fly a fast attitude task)."""
        timed = self.exchange_timed(step, t_s, state, preview)
        if timed.sample_at != self.grid_steps:
            raise InputError("a fast attitude task needs the plant's state within the period")
        return timed.applied

    def timing_report(self, steps: int) -> dict[str, Any]:
        if self.compiled is not None:
            self.compiled.adopt()
        return self.executive.report(steps)

    def timeline(self) -> Timeline:
        if self.compiled is not None:
            self.compiled.adopt()
        return self.executive.timeline()

    def close(self) -> None:
        pass
