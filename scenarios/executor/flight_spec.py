"""What to fly: a FlightSpec names the scenario, the controller, the link and the flight's key."""

from __future__ import annotations

from dataclasses import dataclass

from quadcosim.controller.config import ControllerConfig
from quadcosim.link.simulator.transport_options import TransportOptions
from quadcosim.registry import FIRMWARE_CONTROLLER_NAMES, INPROC, LOCKSTEP
from quadcosim.scenarios.flight.link_model import LinkModel
from quadcosim.scenarios.spec.scenario import Scenario


@dataclass(frozen=True)
class FlightSpec:
    """One flight to fly, whole: nothing about it is decided by who flies it.

    key: what identifies it to its caller (a campaign's SHA-256, compare's "scenario/controller");
    scenario: resolved (duration, seed, plant applied); controller: registry.ALL_CONTROLLER_NAMES;
    link: the in-process link model (None: unimpaired); transport: registry.TRANSPORT_NAMES, with
    the UDP transports' options; config: the controllers' settings (None: controller_config's);
    gcs: HOST:PORT of a ground station the flight is streamed to, or None; gcs_wait_s: how
    long [s] the stream waits for that ground station to speak before the flight starts.
    """

    key: str
    scenario: Scenario
    controller: str
    link: LinkModel | None = None
    transport: str = INPROC
    options: TransportOptions | None = None
    config: ControllerConfig | None = None
    gcs: str | None = None
    gcs_wait_s: float = 0.0


def transport_for(controller: str) -> str:
    """The transport a comparison or a campaign flies `controller` over: firmware in the loop
    (registry.FIRMWARE_CONTROLLER_NAMES) in lockstep, its own process; ours in process."""
    return LOCKSTEP if controller in FIRMWARE_CONTROLLER_NAMES else INPROC
