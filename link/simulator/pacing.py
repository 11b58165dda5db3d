"""The contract of a pacing: when the state of each step goes out and which command applies.

UdpSimulatorTransport (transport.py) owns the sockets, processes and report of a flight; a
pacing, injected into it, is started with the transport's StepChannel once the controller is
connected and runs each step over it. Two keep this contract:
LockstepPacing (lockstep.py: wait for every answer) and RealtimePacing (realtime.py: the wall
clock's schedule, deadlines, failsafe).
"""

from __future__ import annotations

from typing import Protocol

from quadcosim.contract import ActuatorOutput, ReferencePreview, VehicleState
from quadcosim.link.simulator.step_channel import StepChannel


class Pacing(Protocol):
    """How a UDP flight is paced (one instance per flight: it may keep per-flight state)."""

    name: str
    """The transport's name: registry.LOCKSTEP or registry.REALTIME."""
    lockstep_flag: bool
    """A spawned controller sets HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP in its answers."""

    def controller_spin_s(self, control_period_s: float) -> float:
        """A spawned controller's busy-poll before blocking [s], unless LinkTiming sets one."""

    def start(self, channel: StepChannel) -> None:
        """The flight begins: every step goes over channel (the transport's, once connected)."""

    def exchange(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> ActuatorOutput:
        """Deliver the state of step `step` (time t_s [s]); return the command to apply."""
