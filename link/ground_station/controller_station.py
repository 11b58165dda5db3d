"""The controller process seen by a ground station, on a socket of its own (--gcs-listen).

Never the control socket, which keeps dropping every address but its simulator's. Here any
ground station (any system id, a HEARTBEAT of MAV_TYPE_GCS) is answered with the controller's
own HEARTBEAT at once and then at 1 Hz while it keeps talking, and reads the controller's gains
as parameters (PARAM_REQUEST_LIST / READ, PARAM_VALUE with count and index: the values in
effect, as a real-time flight's PARAM_SETs on the control link change them); a PARAM_SET here
is refused with the value unchanged and a STATUSTEXT; commands get COMMAND_ACK UNSUPPORTED. It
speaks as system 1's onboard computer (component 191, MAV_TYPE_ONBOARD_CONTROLLER), so a ground
station that also hears the vehicle stream (system 1, component 1) tells the two apart.

The controller process calls poll() once per pass of its loop (at least every 50 ms); poll
reads what is waiting (bounded), answers, and never blocks or raises on content.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mav

from quadcosim.link.ground_station.station_requests import VehicleData, param_answer
from quadcosim.link.wire import codec
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.parameters import Parameter, vehicle_parameters
from quadcosim.link.wire.udp import Address, UdpSocket, format_address

LOG = logging.getLogger("quadcosim.link.controller.gcs")
IDENTITY = codec.Identity(
    1, mav.MAV_COMP_ID_ONBOARD_COMPUTER, mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID
)
ACCEPTS = frozenset(
    {"HEARTBEAT", "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET", "COMMAND_LONG"}
)
HEARTBEAT_PERIOD_S = 1.0
STATION_TIMEOUT_S = 5.0
"""A ground station silent this long is no longer sent HEARTBEATs."""
MAX_STATIONS = 8
MAX_DATAGRAMS_PER_POLL = 64


class ControllerStation:
    """The controller's ground-station socket at `listen`, serving `parameters`."""

    def __init__(
        self,
        listen: Address,
        parameters: tuple[Parameter, ...],
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.listen = listen
        self.data = VehicleData(None, parameters=parameters, mode="controller")
        self.clock = clock
        self.endpoint = MavlinkEndpoint(IDENTITY, accept_types=ACCEPTS)
        self.socket = UdpSocket(listen, learn_peer=False)
        self.stations: dict[Address, float] = {}
        """Ground station address -> when it last spoke [s]."""
        self.answered = 0
        self._next_heartbeat_s = 0.0
        self._config: Callable[[], object] | None = None

    def follow_gains(self, config: Callable[[], object]) -> None:
        """Serve the parameters of the ControllerConfig config() gives at each request (the
        controller process's gains as a real-time flight changes them, flight_gains.py)."""
        self._config = config

    @property
    def address(self) -> Address:
        return self.socket.address

    def open(self) -> None:
        self.socket.open()
        LOG.info("ground stations: listening on %s", format_address(self.address))

    def close(self) -> None:
        self.socket.close()

    def poll(self) -> None:
        """Answer what is waiting; HEARTBEAT to the stations heard when due."""
        now = self.clock()
        for _ in range(MAX_DATAGRAMS_PER_POLL):
            received = self.socket.poll_from()
            if received is None:
                break
            data, sender = received
            for msg in self.endpoint.parse(data):
                self._handle(msg, sender, now)
        if now >= self._next_heartbeat_s:
            self._next_heartbeat_s = now + HEARTBEAT_PERIOD_S
            for station, heard_s in list(self.stations.items()):
                if now - heard_s > STATION_TIMEOUT_S:
                    del self.stations[station]
                else:
                    self._send(self._heartbeat(), station)

    def _handle(self, msg: mav.MAVLink_message, sender: Address, now: float) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.type != mav.MAV_TYPE_GCS:
                return
            if sender not in self.stations and len(self.stations) >= MAX_STATIONS:
                return
            new = sender not in self.stations
            self.stations[sender] = now
            if new:
                self._send(self._heartbeat(), sender)
            return
        if kind == "COMMAND_LONG":
            replies = [
                mav.MAVLink_command_ack_message(
                    msg.command,
                    mav.MAV_RESULT_UNSUPPORTED,
                    0,
                    0,
                    msg.get_srcSystem(),
                    msg.get_srcComponent(),
                )
            ]
        else:
            if self._config is not None:
                self.data.parameters = vehicle_parameters(self._config(), None)
            replies = param_answer(msg, self.data, now)
        self.answered += bool(replies)
        for reply in replies:
            self._send(reply, sender)

    def _heartbeat(self) -> mav.MAVLink_heartbeat_message:
        return mav.MAVLink_heartbeat_message(
            IDENTITY.mav_type, IDENTITY.autopilot, 0, 0, mav.MAV_STATE_ACTIVE, 3
        )

    def _send(self, msg: mav.MAVLink_message, address: Address) -> None:
        self.socket.send_to(self.endpoint.encode(msg), address)
