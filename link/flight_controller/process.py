"""The controller process: one of the four controllers behind a UDP socket, speaking MAVLink 2.

It knows no scenario. It learns the reference from the SET_POSITION_TARGET_LOCAL_NED stream, the
state and the simulation time from ODOMETRY, and answers each step with HIL_ACTUATOR_CONTROLS
and DEBUG_FLOAT_ARRAY (ControllerSession does the logic). HEARTBEAT goes out at 1 Hz and at once
when the status changes; TIMESYNC requests are answered at once.

Addressing: --listen HOST:PORT waits for a simulator and replies to the address it last heard
a valid packet from; --connect HOST:PORT sends to a simulator that listens there (the bench
spawns its controller this way, so no port has to be agreed in advance). Every datagram is
screened by MavlinkEndpoint; nothing that arrives can raise out of the loop.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import threading
import time
from collections.abc import Callable

from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.link.flight_controller.process_options import (
    READY_PREFIX,
    SUMMARY_PREFIX,
    ControllerProcessOptions,
)
from quadcosim.link.flight_controller.session import ControllerSession
from quadcosim.link.wire import codec, housekeeping
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.signing import SigningConfig
from quadcosim.link.wire.tlog import TlogWriter
from quadcosim.link.wire.udp import DEFAULT_HOST, Address, UdpSocket, format_address

LOG = logging.getLogger("quadcosim.link.controller")
CONTROLLER_ACCEPTS = ("ODOMETRY", "SET_POSITION_TARGET_LOCAL_NED", "HEARTBEAT", "TIMESYNC")
MAX_BLOCK_S = 0.05
"""Longest single blocking wait, so a stop request or a due HEARTBEAT is never late by more."""
MAX_BATCH = 64
"""Datagrams read in one go before answering (bounded, so a flood cannot starve the loop)."""


class ControllerProcess:
    """The controller's UDP loop: start(), serve_forever() until stop(), then close()."""

    def __init__(self, options: ControllerProcessOptions) -> None:
        self.options = options
        controller = make_controller(options.controller, options.config)
        controller.reset()
        self.session = ControllerSession(
            controller,
            Mixer(options.config.vehicle),
            options.controller,
            lockstep=options.lockstep,
            state_timeout_s=options.state_timeout_s,
        )
        self._tlog = TlogWriter(options.tlog_path) if options.tlog_path else None
        signing = SigningConfig.from_key_file(options.signing_key) if options.signing_key else None
        self.endpoint = MavlinkEndpoint(
            codec.CONTROLLER,
            codec.SIMULATOR.system_id,
            signing=signing,
            accept_types=CONTROLLER_ACCEPTS,
            recorder=self._tlog,
        )
        self.socket = UdpSocket(
            options.listen or (DEFAULT_HOST, 0), remote=options.connect, learn_peer=False
        )
        self.handler_errors = 0
        self._stop = threading.Event()
        self._next_heartbeat_s = 0.0
        self._status = self.session.status

    @property
    def address(self) -> Address:
        return self.socket.address

    def start(self) -> None:
        """Open the socket (and the tlog); with connect, announce ourselves at once."""
        if self._tlog is not None:
            self._tlog.open()
        self.socket.open()
        if self.options.connect is not None:
            self._send_heartbeat()

    def stop(self) -> None:
        """Ask serve_forever() to return (thread- and signal-safe)."""
        self._stop.set()

    def close(self) -> None:
        self.socket.close()
        if self._tlog is not None:
            self._tlog.close()

    def serve_forever(self, should_stop: Callable[[], bool] = lambda: False) -> None:
        """Answer the simulator until stop() or should_stop() is true."""
        while not (self._stop.is_set() or should_stop()):
            self._housekeeping()
            timeout_s = min(max(self._next_heartbeat_s - time.monotonic(), 0.0), MAX_BLOCK_S)
            received = self.socket.wait_from(timeout_s, self.options.spin_s)
            if received is not None:
                batch = [received]
                while len(batch) < MAX_BATCH and (more := self.socket.poll_from()) is not None:
                    batch.append(more)
                self.handle_datagrams(batch)

    def handle_datagrams(self, batch: list[tuple[bytes, Address]]) -> None:
        """Screen, decode and answer datagrams that arrived together; never raises on content.

        Setpoints and TIMESYNC are handled first; of several ODOMETRY only the newest is
        answered (a controller that fell behind answers the present, not its backlog).
        """
        newest: codec.Odometry | None = None
        for data, sender in batch:
            for item in self._accept(data, sender):
                if isinstance(item, codec.Odometry):
                    if newest is not None:
                        self.session.counters.superseded_odometry += 1
                        if item.time_us < newest.time_us:
                            continue
                    newest = item
                else:
                    self._answer(item)
        if newest is not None:
            self._answer(newest)
        if self.session.status != self._status:
            self._send_heartbeat()

    def _accept(self, data: bytes, sender: Address) -> list:
        items = self.endpoint.decode(data)
        if items and self.options.listen is not None and self.socket.peer != sender:
            first = self.socket.peer is None
            self.socket.peer = sender
            LOG.info("simulator at %s", format_address(sender))
            if first:
                self._send_heartbeat()
        return items

    def _answer(self, item) -> None:
        try:
            replies = self._dispatch(item)
        except Exception as error:  # a bug must not take the link down; count, log
            self.handler_errors += 1
            LOG.error("error handling %s: %r", type(item).__name__, error)
            return
        if replies:  # one datagram, actuators first: one send here, one wake-up over there
            self.socket.send(b"".join(self.endpoint.encode(msg) for msg in replies))

    def summary(self) -> dict:
        """Counters of every layer, for the log line printed at exit."""
        return {
            "session": self.session.counters.as_dict(),
            "setpoints": self.session.setpoints.counters.as_dict(),
            "link": self.endpoint.counters.as_dict(),
            "udp": vars(self.socket.counters).copy(),
            "handler_errors": self.handler_errors,
        }

    def _dispatch(self, item) -> list:
        if isinstance(item, codec.Odometry):
            return self.session.on_odometry(item, time.monotonic_ns())
        if isinstance(item, codec.Setpoint):
            self.session.on_setpoint(item)
        elif isinstance(item, housekeeping.Timesync):
            return self.session.on_timesync(item, time.monotonic_ns())
        return []

    def _housekeeping(self) -> None:
        if self.session.check_link(time.monotonic_ns()):
            self._send_heartbeat()
        elif time.monotonic() >= self._next_heartbeat_s:
            self._send_heartbeat()

    def _send_heartbeat(self) -> None:
        self._status = self.session.status
        self._next_heartbeat_s = time.monotonic() + housekeeping.HEARTBEAT_PERIOD_S
        if self.socket.peer is not None:
            self.socket.send(self.endpoint.encode(self.session.heartbeat()))


def run_controller_process(options: ControllerProcessOptions) -> int:
    """The `quadcosim controller` command: serve until SIGTERM/SIGINT (or the parent is gone)."""
    import signal

    process = ControllerProcess(options)
    parent_pid = os.getppid()

    def parent_gone() -> bool:
        return options.exit_with_parent and os.getppid() != parent_pid

    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: process.stop())
    process.start()
    try:
        print(f"{READY_PREFIX}{format_address(process.address)}", flush=True)
        process.serve_forever(parent_gone)
    finally:
        process.close()
        print(SUMMARY_PREFIX + json.dumps(process.summary()), file=sys.stderr, flush=True)
    return 0
