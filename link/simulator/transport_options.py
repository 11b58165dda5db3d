"""TransportOptions: everything a UDP transport needs beyond the controller's name and config."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from quadcosim.link.relay.impairment import Impairment
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.registry import COMPILED_STEP

CONTROLLER_LOG_FILE = "controller.log"
"""Beside the tlog (TransportOptions.tlog_path): the spawned controller process's log."""


@dataclass(frozen=True)
class TransportOptions:
    """Options of the UDP transports (ignored in-process).

    signing_key: 32-byte MAVLink 2 signing key file, or None; tlog_path: where to record every
    message of the run, or None; report_path: where to write the link report (JSON) at close,
    or None; controller_endpoint: HOST:PORT of a controller someone else runs (None: spawn our
    own on loopback); impairment: put a UdpRelay with this impairment (both directions, seeded
    with impairment_seed) between the two sides; timing: waits, timeouts and schedule;
    controller_step: how the spawned controller's steps run (registry.STEP_IMPLEMENTATIONS,
    a scenario's `step`, --step; the flight worker passes the scenario's).
    """

    signing_key: Path | None = None
    tlog_path: Path | None = None
    report_path: Path | None = None
    controller_endpoint: str | None = None
    impairment: Impairment | None = None
    impairment_seed: int = 0
    timing: LinkTiming = field(default_factory=LinkTiming)
    controller_step: str = COMPILED_STEP
