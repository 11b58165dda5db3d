"""UdpSimulatorTransport against someone else's controller (a thread on loopback): both pacings,
a controller that sends no DEBUG_FLOAT_ARRAY, one that stops sending them, one that never
answers; the factory's names."""

import math
import threading

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Command, ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.errors import InputError
from quadcosim.link.simulator.link_errors import LinkLostError
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.link.simulator.transport import udp_transport
from quadcosim.link.simulator.transport_options import TransportOptions
from quadcosim.link.wire import codec, housekeeping
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.udp import UdpSocket, format_address
from quadcosim.registry import LOCKSTEP, REALTIME
from quadcosim.units import US_PER_S

CONFIG = ControllerConfig()
PERIOD_S = CONFIG.control_period_s
HOVER_FRACTION = CONFIG.vehicle.hover_thrust_n / 4.0 / CONFIG.vehicle.max_rotor_thrust_n
STEPS = 5


class EchoController:
    """A minimal external controller: HEARTBEAT back to each HEARTBEAT, a hover answer to each
    ODOMETRY (unless answer is False), and DEBUG_FLOAT_ARRAY up to internals_until_s only."""

    def __init__(self, *, answer=True, internals_until_s=-1.0):
        self.answer = answer
        self.internals_until_us = round(internals_until_s * US_PER_S)
        self.socket = UdpSocket(("127.0.0.1", 0))
        self.endpoint = MavlinkEndpoint(codec.CONTROLLER, codec.SIMULATOR.system_id)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self):
        self.socket.open()
        self._thread.start()
        return self

    def __exit__(self, *exc_info):
        self._stop.set()
        self._thread.join()
        self.socket.close()

    @property
    def address(self):
        return format_address(self.socket.address)

    def _run(self):
        while not self._stop.is_set():
            received = self.socket.recv_from(0.01)
            for item in self.endpoint.decode(received[0]) if received else ():
                for msg in self._replies(item):
                    self.socket.send(self.endpoint.encode(msg))

    def _replies(self, item):
        if isinstance(item, housekeeping.Heartbeat):
            yield housekeeping.heartbeat_message(
                codec.CONTROLLER, mav.MAV_STATE_ACTIVE, True, "pid"
            )
        elif isinstance(item, codec.Odometry) and self.answer:
            fractions = np.full(4, HOVER_FRACTION)
            yield codec.actuator_message(codec.ActuatorControls(item.time_us, fractions, True))
            if item.time_us <= self.internals_until_us:
                command = Command(np.array([CONFIG.vehicle.hover_thrust_n, 0.0, 0.0, 0.0]))
                yield codec.internals_message(
                    codec.ControllerInternals(item.time_us, command, 0.25)
                )


def _preview(t_s, rows):
    t = t_s + PERIOD_S * np.arange(rows)
    position = np.tile([0.0, 0.0, 1.0], (rows, 1))
    return ReferencePreview(
        t, position, np.zeros((rows, 3)), np.zeros((rows, 3)), np.zeros(rows), np.zeros(rows)
    )


def _fly(kind, controller, timing=None):
    options = TransportOptions(
        controller_endpoint=controller.address, timing=timing or LinkTiming()
    )
    transport = udp_transport(kind, "external", CONFIG, options)
    state = VehicleState.hover_at(np.array([0.0, 0.0, 1.0]))
    transport.start()
    try:
        outputs = [
            transport.exchange(
                k, k * PERIOD_S, state, _preview(k * PERIOD_S, transport.preview_steps)
            )
            for k in range(STEPS)
        ]
    finally:
        transport.close()
    return transport, outputs


@pytest.mark.parametrize("kind", [LOCKSTEP, pytest.param(REALTIME, marks=pytest.mark.realtime)])
def test_a_controller_without_internals_flies_with_unknown_diagnostics(kind):
    with EchoController() as controller:
        transport, outputs = _fly(kind, controller)
    assert transport.name == kind and transport.stats.steps == STEPS
    for output in outputs:
        np.testing.assert_allclose(
            output.rotor_thrusts_n, CONFIG.vehicle.hover_thrust_n / 4.0, rtol=1e-6
        )
    # Unknown (NaN) for every answer; in real time a step whose answer missed its deadline
    # holds the previous command, computed by nobody this step (0 ms): at most one per miss.
    held = sum(output.controller_ms == 0.0 for output in outputs)
    assert sum(math.isnan(output.controller_ms) for output in outputs) + held == STEPS
    assert held <= transport.stats.deadline_misses
    assert [e.kind for e in transport.stats.events].count("no-internals") == 1
    assert transport.stats.internals_missing == 0
    assert transport.report()["packets"]["lost"] <= transport.stats.deadline_misses


def test_internals_that_stop_coming_are_counted_missing():
    with EchoController(internals_until_s=2 * PERIOD_S) as controller:
        transport, outputs = _fly(LOCKSTEP, controller)
    assert [o.controller_ms for o in outputs] == pytest.approx([0.25, 0.25, 0.25, 0.0, 0.0])
    assert transport.stats.internals_missing == STEPS - 3
    assert "no-internals" not in [e.kind for e in transport.stats.events]


@pytest.mark.parametrize("kind", [LOCKSTEP, REALTIME])
def test_the_startup_hold_gives_up_in_the_transports_name(kind):
    timing = LinkTiming(answer_timeout_s=0.01, first_answer_timeout_s=0.05)
    with EchoController(answer=False) as controller:
        with pytest.raises(LinkLostError) as lost:
            _fly(kind, controller, timing)
        address = controller.address
    message = str(lost.value)
    assert message.startswith(f"{kind}: no HIL_ACTUATOR_CONTROLS for step 0 (t = 0.000 s)")
    assert f"from the controller at {address} after" in message


def test_unknown_kinds_and_unstarted_transports_are_refused():
    with pytest.raises(InputError, match="unknown UDP transport 'inproc'"):
        udp_transport("inproc", "pid", CONFIG, TransportOptions())
    transport = udp_transport(LOCKSTEP, "pid", CONFIG, TransportOptions())
    with pytest.raises(RuntimeError, match="not started"):
        transport.exchange(0, 0.0, VehicleState.hover_at(np.zeros(3)), _preview(0.0, 22))
