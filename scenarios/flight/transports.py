"""Build the transport a run asks for: in-process, or the UDP simulator side of the link."""

from __future__ import annotations

from quadcosim.contract import Transport
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.errors import InputError
from quadcosim.link.simulator.transport_options import TransportOptions
from quadcosim.registry import ALL_CONTROLLER_NAMES, INPROC, LOCKSTEP, REALTIME, TRANSPORT_NAMES
from quadcosim.scenarios.flight.inproc import InProcessTransport
from quadcosim.scenarios.flight.link_model import LinkModel, RecordedLink
from quadcosim.scenarios.flight.timed_inproc import TimedInProcessTransport
from quadcosim.timing.deployment import Deployment, to_ns


def check_timed_link(link: LinkModel | RecordedLink | None, computer: Deployment) -> None:
    """InputError for an impaired in-process link on a flight computer (its delays are whole
    control steps, the flight computer's its own: not both at once)."""
    if link is not None and link.impaired:
        raise InputError(
            f"flight computer {computer.target!r}: the in-process link model cannot impair a "
            "flight on a flight computer; fly one or the other"
        )


def check_computer_reaches(
    computer: Deployment, kind: str, options: TransportOptions, control_period_s: float
) -> None:
    """InputError for a flight computer the transport cannot model: someone else's controller
    (it has its own timing), or a fast attitude task in real time (it needs the state within
    the control period, which the real-time transport does not send)."""
    if computer.ideal or kind == INPROC:
        return
    if options.controller_endpoint is not None:
        raise InputError(
            f"flight computer {computer.target!r}: the controller at "
            f"{options.controller_endpoint} is someone else's and has its own timing; a flight "
            "computer models ours (leave --flight-computer out, or fly ours)"
        )
    attitude_s = computer.attitude_period_s
    if kind == REALTIME and attitude_s is not None and to_ns(attitude_s) < to_ns(control_period_s):
        raise InputError(
            f"flight computer {computer.target!r}: a fast attitude task (attitude_period_s = "
            f"{computer.attitude_period_s:g} s) needs the state within the control period, "
            f"which the {kind} transport does not send; fly it {INPROC} or {LOCKSTEP}"
        )


def make_transport(
    kind: str,
    controller_name: str,
    config: ControllerConfig | None = None,
    options: TransportOptions | None = None,
    link: LinkModel | RecordedLink | None = None,
    computer: Deployment | None = None,
) -> Transport:
    """A transport of `kind` (registry.TRANSPORT_NAMES) reaching a fresh controller.

    lockstep / realtime spawn `quadcosim controller` on loopback at start() unless
    options.controller_endpoint names someone else's controller (then controller_name is only
    a label). `link`: the in-process link model (scenarios/flight/link_model.py); the UDP transports
    take theirs from options.impairment. `computer`: the flight computer the controller runs
    on (default ideal; in process scenarios/flight/timed_inproc.py, over UDP
    link/simulator/on_flight_computer.py). Nothing opens or starts before
    start(). Unknown names raise InputError.
    """
    config = config or ControllerConfig()
    options = options or TransportOptions()
    computer = computer or Deployment()
    if kind not in TRANSPORT_NAMES:
        raise InputError(f"unknown transport {kind!r}; choose one of {', '.join(TRANSPORT_NAMES)}")
    external = kind != INPROC and options.controller_endpoint is not None
    if not external and controller_name not in ALL_CONTROLLER_NAMES:
        raise InputError(
            f"unknown controller {controller_name!r}; "
            f"choose one of {', '.join(ALL_CONTROLLER_NAMES)}"
        )
    if kind == INPROC:
        controller = make_controller(controller_name, config)
        if not computer.ideal:
            check_timed_link(link, computer)
            return TimedInProcessTransport(
                controller, Mixer(config.vehicle), computer, config.control_period_s, config.vehicle
            )
        return InProcessTransport(controller, Mixer(config.vehicle), link)
    check_computer_reaches(computer, kind, options, config.control_period_s)
    if link is not None and link.impaired:
        raise InputError(
            f"the link model is in-process only; over {kind} impair the link with the relay "
            "(TransportOptions.impairment)"
        )
    from quadcosim.link.simulator.transport import udp_transport

    udp = udp_transport(kind, controller_name, config, options, computer)
    if computer.ideal:
        return udp
    from quadcosim.link.simulator.on_flight_computer import (
        LockstepOnFlightComputer,
        UdpOnFlightComputer,
    )

    if kind == LOCKSTEP:
        return LockstepOnFlightComputer(udp, computer, config.control_period_s)
    return UdpOnFlightComputer(udp, computer)
