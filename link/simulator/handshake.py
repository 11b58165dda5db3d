"""Bringing the controller into a flight: wait for its HEARTBEAT, start the session, end it.

ControllerHandshake.connect() waits (LinkTiming.connect_timeout_s at most) for the controller's
HEARTBEAT, saying hello every HELLO_PERIOD_S to an external controller, then starts the flight
session (docs/mavlink.md §5) and waits (session_ack_timeout_s at most) for its COMMAND_ACK:
accepted, the flight has its session; refused, ControllerConnectError; busy with another
simulator's flight, asked again every BUSY_RETRY_S until the connect deadline; no answer, or
one that knows nothing of sessions, and it flies without one. end_session() ends it at close.
Every error says where the controller is and why it may not have answered (wire/rejections.py).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mav

from quadcosim.link.simulator.link_errors import ControllerConnectError
from quadcosim.link.simulator.sim_link import SimulatorLink
from quadcosim.link.simulator.spawn import ControllerChild
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.link.wire.rejections import Rejections
from quadcosim.link.wire.udp import Address, format_address

HELLO_PERIOD_S = 0.2
"""Before an external controller has answered, our HEARTBEAT goes out this often."""
CONNECT_POLL_S = 0.05
SESSION_RESEND_S = 0.1
"""The session start is sent again this often until the controller answers it."""
BUSY_RETRY_S = 0.2
"""A controller busy with another simulator's flight is asked again this often."""


class ControllerHandshake:
    """The start of one flight with one controller: ours (child) or an external endpoint.

    signed: our packets are signed (a controller with another key drops them silently);
    log_path: where the child's whole output goes, or None.
    """

    def __init__(
        self,
        link: SimulatorLink,
        timing: LinkTiming,
        rejections: Rejections,
        *,
        child: ControllerChild | None,
        endpoint_address: Address | None,
        signed: bool,
        log_path: Path | None,
    ) -> None:
        self.link = link
        self.timing = timing
        self.rejections = rejections
        self.child = child
        self.endpoint_address = endpoint_address
        self.signed = signed
        self.log_path = log_path
        self._connect_deadline = 0.0

    def connect(self, mode: str, control_period_us: int) -> None:
        """Wait for the controller's HEARTBEAT, then start a `mode` session (lockstep |
        realtime) of control period control_period_us [µs] at simulation time 0."""
        self._wait_for_heartbeat()
        self._start_session(mode, control_period_us)

    def _wait_for_heartbeat(self) -> None:
        link, timing = self.link, self.timing
        deadline = self._connect_deadline = time.monotonic() + timing.connect_timeout_s
        next_hello = 0.0
        while link.peer_status is None:
            now = time.monotonic()
            if self.child is not None and not self.child.alive():
                raise ControllerConnectError(
                    f"the controller process exited with code "
                    f"{self.child.returncode()} before it answered: "
                    f"{self.child.tail()}{self._log_hint()}"
                )
            if now >= deadline:
                raise ControllerConnectError(
                    f"no HEARTBEAT from the controller ({self._where()}) within "
                    f"{timing.connect_timeout_s:g} s{self.rejections.describe() or self._silence()}"
                    f"{self._child_output()}"
                )
            if self.endpoint_address is not None and now >= next_hello:
                link.heartbeat()
                next_hello = now + HELLO_PERIOD_S
            link.pump(CONNECT_POLL_S, 0.0, lambda: link.peer_status is not None)

    def _start_session(self, mode: str, control_period_us: int) -> None:
        """Start the flight session: wait (bounded) for the controller's COMMAND_ACK."""
        link, timing = self.link, self.timing
        link.start_session(mode, control_period_us, 0)
        now = time.monotonic()
        ack_deadline = now + timing.session_ack_timeout_s
        next_send = now + SESSION_RESEND_S
        busy_logged = False
        while True:
            link.pump(SESSION_RESEND_S / 2, 0.0, lambda: link.session_result is not None)
            result, now = link.session_result, time.monotonic()
            if result == mav.MAV_RESULT_ACCEPTED:
                return
            if result in (mav.MAV_RESULT_DENIED, mav.MAV_RESULT_FAILED):
                raise ControllerConnectError(
                    f"the controller ({self._where()}) refused the flight session: {self._said()}"
                )
            if result == mav.MAV_RESULT_TEMPORARILY_REJECTED:
                if not busy_logged:
                    busy_logged = True
                    link.event(
                        "session",
                        f"the controller is busy with another simulator's flight "
                        f"({self._said()}); asking again every {BUSY_RETRY_S:g} s",
                    )
                if now >= self._connect_deadline:
                    raise ControllerConnectError(
                        f"the controller ({self._where()}) stayed busy with another "
                        f"simulator's flight for {timing.connect_timeout_s:g} s: {self._said()}"
                    )
                link.session_result = None
                link.pump(BUSY_RETRY_S, 0.0, lambda: False)
                link.resend_session()
                next_send = time.monotonic() + SESSION_RESEND_S
                continue
            if result is not None or now >= ack_deadline:
                answer = (
                    f"answered {mav.enums['MAV_RESULT'][result].name}"
                    if result in mav.enums["MAV_RESULT"]
                    else f"sent no COMMAND_ACK within {timing.session_ack_timeout_s:g} s"
                )
                link.event(
                    "session",
                    f"the controller {answer} to the session start: flying without a session "
                    "(it knows nothing of them; docs/mavlink.md §5)",
                    logging.INFO,
                )
                link.fly_without_session()
                return
            if now >= next_send:
                link.resend_session()
                next_send = now + SESSION_RESEND_S

    def _silence(self) -> str:
        """Why nothing at all may have come back, when nothing did."""
        if self.link.endpoint.counters.packets_accepted or self.link.socket.counters.received:
            return ""
        if self.signed:
            return (
                "; nothing came back at all: a controller with another signing key (or none) "
                "drops our signed packets without a word (keys differ?)"
            )
        return "; nothing came back at all: is a controller listening there?"

    def _where(self) -> str:
        if self.endpoint_address is not None:
            return format_address(self.endpoint_address)
        return f"process {self.child.pid}" if self.child is not None else "(none)"

    def _said(self) -> str:
        said = self.link.statustext[-1] if self.link.statustext else ""
        return said or "it gave no reason (no STATUSTEXT)"

    def _log_hint(self) -> str:
        if self.log_path is None:
            return ""
        return f" (its whole output goes to {self.log_path})"

    def _child_output(self) -> str:
        if self.child is None:
            return ""
        return f"; the controller process's last lines: {self.child.tail()}{self._log_hint()}"


def end_session(link: SimulatorLink | None, timing: LinkTiming) -> None:
    """Tell the controller the flight is over and wait (bounded) for its ACK; nothing to do
    when the link is closed or the session was never accepted."""
    if link is None or not link.is_open or not link.session_accepted:
        return
    for _ in range(2):
        link.end_session()
        if link.pump(timing.session_end_wait_s / 2, 0.0, lambda: link.session_ended):
            return
