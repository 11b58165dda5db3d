"""Build the transport a run asks for: inproc, lockstep or realtime."""

from __future__ import annotations

from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.factory import CONTROLLER_NAMES, make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.link.inproc import InProcessTransport
from quadcosim.link.options import TransportOptions
from quadcosim.link.transport import Transport

TRANSPORT_NAMES = ("inproc", "lockstep", "realtime")

__all__ = ["TRANSPORT_NAMES", "TransportOptions", "make_transport"]


def make_transport(
    kind: str,
    controller_name: str,
    config: ControllerConfig | None = None,
    options: TransportOptions | None = None,
) -> Transport:
    """A transport of `kind` reaching a fresh controller `controller_name`.

    lockstep / realtime spawn `quadcosim controller` on loopback at start() unless
    options.controller_endpoint names someone else's controller (then controller_name is only
    a label). Nothing opens or starts before start().
    """
    config = config or ControllerConfig()
    options = options or TransportOptions()
    if kind not in TRANSPORT_NAMES:
        raise ValueError(f"unknown transport {kind!r}; choose one of {', '.join(TRANSPORT_NAMES)}")
    external = kind != "inproc" and options.controller_endpoint is not None
    if not external and controller_name not in CONTROLLER_NAMES:
        raise ValueError(
            f"unknown controller {controller_name!r}; choose one of {', '.join(CONTROLLER_NAMES)}"
        )
    if kind == "inproc":
        return InProcessTransport(make_controller(controller_name, config), Mixer(config.vehicle))
    from quadcosim.link.udp_transport import LockstepTransport, RealtimeTransport

    transport_class = LockstepTransport if kind == "lockstep" else RealtimeTransport
    return transport_class(controller_name, config, options)
