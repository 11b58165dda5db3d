"""Build the transport a run asks for: inproc, lockstep or realtime."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.link.inproc import InProcessTransport
from quadcosim.link.transport import Transport

TRANSPORT_NAMES = ("inproc", "lockstep", "realtime")


@dataclass(frozen=True)
class TransportOptions:
    """Options of the UDP transports (ignored in-process).

    signing_key: 32-byte MAVLink 2 signing key file, or None; tlog_path: where to record every
    message of the run, or None.
    """

    signing_key: Path | None = None
    tlog_path: Path | None = None


def make_transport(kind: str, controller_name: str, config: ControllerConfig | None = None,
                   options: TransportOptions | None = None) -> Transport:
    """A transport of `kind` reaching a fresh controller `controller_name`."""
    config = config or ControllerConfig()
    if kind not in TRANSPORT_NAMES:
        raise ValueError(f"unknown transport {kind!r}; choose one of {', '.join(TRANSPORT_NAMES)}")
    if kind == "inproc":
        return InProcessTransport(make_controller(controller_name, config), Mixer(config.vehicle))
    raise NotImplementedError(f"transport {kind!r} is not built yet")
