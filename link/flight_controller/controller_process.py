"""The controller process: one of the four controllers behind a UDP socket, speaking MAVLink 2.

It knows no scenario. It learns the reference from the SET_POSITION_TARGET_LOCAL_NED stream, the
state and the simulation time from ODOMETRY, and answers each step with HIL_ACTUATOR_CONTROLS
and DEBUG_FLOAT_ARRAY (ControllerSession does the logic). HEARTBEAT goes out at 1 Hz and at once
when the status changes; TIMESYNC requests are answered at once.

Flights as sessions (docs/mavlink.md §5): it serves any number of flights, one at a time. A
session start (COMMAND_LONG MAV_CMD_USER_1) begins one, a session end disarms it quietly; both
are acknowledged with COMMAND_ACK. A simulator that knows nothing of sessions still flies: its
first message begins a flight (not with signing, where only the handshake does).

Addressing: --listen HOST:PORT waits for a simulator; the reply address is pinned to the
simulator of the current flight (the sender of its accepted session start, or of its first
message). A packet from any other address never moves it: a HEARTBEAT gets one HEARTBEAT back
(rate-limited), a session start an answer (busy, unless with signing it starts a newer
session), everything else is counted (other_address) and logged once per address; gate.py
(SessionGate) holds these rules. Once no flight is live (ended, or silent for the state
timeout) the next simulator may take over. --connect HOST:PORT sends to a simulator that
listens there (the bench spawns its controller this way); its socket drops every other address.
A datagram from an address other than the simulator served gets only a header check and a
rate budget (StrangerScreen) before anything decodes it, so a flood cannot starve the flight;
every datagram decoded is screened by MavlinkEndpoint; nothing that arrives can raise out of
the loop. Side tasks (--gcs-listen's ground-station socket) are polled once per loop pass.

On a flight computer the executive answers, in real time held to its completion (timed_answers).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence

from pymavlink.dialects.v20 import common as mav

from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.link.flight_controller.controller_session import ControllerSession
from quadcosim.link.flight_controller.gate import SessionGate, stranger_messages
from quadcosim.link.flight_controller.process_options import (
    ControllerProcessOptions,
    SideTask,
    idle_before_spin_s,
)
from quadcosim.link.flight_controller.timed_answers import HeldAnswers, timed_answers
from quadcosim.link.wire import (
    codec,
    gain_messages,
    housekeeping,
    session_messages,
    setpoints,
    step_codec,
)
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.screen import StrangerScreen
from quadcosim.link.wire.signing import SigningConfig
from quadcosim.link.wire.tlog import TlogWriter
from quadcosim.link.wire.udp import DEFAULT_HOST, Address, UdpSocket, format_address
from quadcosim.threads import blas_threads
from quadcosim.units import US_PER_MS, US_PER_S

LOG = logging.getLogger("quadcosim.link.controller")
CONTROLLER_ACCEPTS = (
    "ODOMETRY",
    "SET_POSITION_TARGET_LOCAL_NED",
    "HEARTBEAT",
    "TIMESYNC",
    "COMMAND_LONG",
    "PARAM_SET",
)
MAX_BLOCK_S = 0.05
"""Longest single blocking wait, so a stop request or a due HEARTBEAT is never late by more."""
MAX_BATCH = 64
"""Datagrams read in one go before answering (bounded, so a flood cannot starve the loop)."""


class ControllerProcess:
    """The controller's UDP loop: start(), serve_forever() until stop(), then close()."""

    def __init__(
        self, options: ControllerProcessOptions, side_tasks: Sequence[SideTask] = ()
    ) -> None:
        self.options = options
        self.side_tasks = tuple(side_tasks)
        controller = make_controller(options.controller, options.config)
        controller.reset()
        mixer = Mixer(options.config.vehicle)
        self.session = ControllerSession(
            controller,
            mixer,
            options.controller,
            lockstep=options.lockstep,
            state_timeout_s=options.state_timeout_s,
            timed=timed_answers(controller, mixer, options.flight_computer, options.config),
            config=options.config,
            step=options.step,
        )
        for task in self.side_tasks:  # a ground-station socket serves the gains in effect
            follow = getattr(task, "follow_gains", None)
            if follow is not None:
                follow(lambda: self.session.gains.config)
        self._held, self._received_ns = HeldAnswers(), 0
        self._tlog = TlogWriter(options.tlog_path) if options.tlog_path else None
        signing = SigningConfig.from_key_file(options.signing_key) if options.signing_key else None
        self.signing = signing is not None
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
        self.gate = SessionGate(
            round(options.config.control_period_s * US_PER_S),
            signing=self.signing,
            state_timeout_s=options.state_timeout_s,
        )
        self.screen = StrangerScreen(
            codec.SIMULATOR.system_id,
            stranger_messages(self.signing),
        )
        self.handler_errors = 0
        self._stop = threading.Event()
        self._next_heartbeat_s = 0.0
        self._status = self.session.status

    @property
    def address(self) -> Address:
        return self.socket.address

    def start(self) -> None:
        """Open the socket (and the tlog); with connect, announce ourselves at once. The
        compiled step codec is built or loaded first, not at the first step."""
        step_codec.load_library()
        if self._tlog is not None:
            self._tlog.open()
        self.socket.open()
        for task in self.side_tasks:
            task.open()
        if self.options.connect is not None:
            self._send_heartbeat()

    def stop(self) -> None:
        """Ask serve_forever() to return (thread- and signal-safe)."""
        self._stop.set()

    def close(self) -> None:
        self.socket.close()
        for task in self.side_tasks:
            task.close()
        if self._tlog is not None:
            self._tlog.close()

    def serve_forever(self, should_stop: Callable[[], bool] = lambda: False) -> None:
        """Answer the simulator until stop() or should_stop() is true."""
        while not (self._stop.is_set() or should_stop()):
            self._housekeeping()
            for datagram in self._held.due(time.monotonic_ns()):
                self.socket.send(datagram)
            timeout_s = min(max(self._next_heartbeat_s - time.monotonic(), 0.0), MAX_BLOCK_S)
            timeout_s = self._held.wait_s(timeout_s, time.monotonic_ns())
            due_ns = self.session.next_state_ns(), self._held.next_due_ns()
            idle_s = idle_before_spin_s(time.monotonic_ns(), *due_ns)
            received = self.socket.wait_from(timeout_s, self.options.spin_s, idle_s)
            if received is not None:
                batch = [received]
                while len(batch) < MAX_BATCH and (more := self.socket.poll_from()) is not None:
                    batch.append(more)
                self.handle_datagrams(batch)

    def handle_datagrams(self, batch: list[tuple[bytes, Address]]) -> None:
        """Screen, decode and answer datagrams that arrived together; never raises on content.

        Setpoints, TIMESYNC and commands are handled first; of several ODOMETRY only the newest
        is answered (a controller that fell behind answers the present, not its backlog).
        """
        self._received_ns = time.monotonic_ns()
        newest: codec.Odometry | None = None
        screening = self.options.listen is not None
        for data, sender in batch:
            if screening and sender != self.socket.peer and not self._admit(data, sender):
                continue
            try:
                items = self._accept(data, sender)
            except Exception as error:  # a bug must not take the link down; count, log
                self.handler_errors += 1
                LOG.error("error screening a datagram from %s: %r", _name(sender), error)
                continue
            for item in items:
                if isinstance(item, codec.Odometry):
                    if newest is not None:
                        self.session.counters.superseded_odometry += 1
                        if item.time_us < newest.time_us:
                            continue
                    newest = item
                else:
                    self._answer(item, sender)
        if newest is not None:
            self._answer(newest, self.socket.peer)
        if self.session.status != self._status:
            self._send_heartbeat()

    # -- who is heard ------------------------------------------------------------------------
    def _admit(self, data: bytes, sender: Address) -> bool:
        """Whether a stranger's datagram may be decoded (StrangerScreen); the address of one
        dropped unparsed is logged once, as for other_address."""
        now_s = time.monotonic()
        if self.screen.admit(data, sender, now_s):
            return True
        self.gate.note_other(sender, self.socket.peer, now_s)
        return False

    def _accept(self, data: bytes, sender: Address) -> list:
        """The items of a datagram that the current flight's simulator may act on."""
        items = self.endpoint.decode(data)
        if not items:
            return items
        self._allow_implicit(sender)
        if self.options.listen is None or sender == self.socket.peer:
            return items
        out = []
        for item in items:
            if isinstance(item, session_messages.SessionStart):
                out.append(item)  # decided in _dispatch: busy, refused, or a newer session
            elif isinstance(item, housekeeping.Heartbeat):
                self._reply_heartbeat(sender)
            elif (
                isinstance(item, codec.Odometry | setpoints.Setpoint)
                and self.session.implicit_allowed
                and not self.session.is_live(time.monotonic_ns())
            ):
                self.session.end()  # the old simulator is gone: a new one without a handshake
                self._move_peer(sender)
                out.append(item)
            else:
                self._count_other(sender)
        return out

    def _allow_implicit(self, sender: Address) -> None:
        allowed, why = self.gate.implicit_policy(sender)
        self.session.implicit_allowed = allowed
        if not allowed:
            self.session.implicit_refusal = why

    def _move_peer(self, sender: Address) -> None:
        first = self.socket.peer is None
        if not first:
            self.gate.counters.peer_changes += 1
        self.socket.peer = sender
        LOG.info("simulator at %s", format_address(sender))
        if first:
            self._send_heartbeat()

    def _reply_heartbeat(self, sender: Address) -> None:
        """One HEARTBEAT back to a newcomer, rate-limited (SessionGate)."""
        if self.gate.may_reply_heartbeat(sender, time.monotonic()):
            self.socket.send_to(self.endpoint.encode(self.session.heartbeat()), sender)

    def _count_other(self, sender: Address) -> None:
        self.gate.count_other(sender, self.socket.peer, time.monotonic())

    # -- sessions ----------------------------------------------------------------------------
    def _on_session_start(self, start: session_messages.SessionStart, sender: Address) -> list:
        self.gate.heard_session_start(sender)
        from_peer = sender == self.socket.peer
        result, reason = self.gate.decide(
            start,
            from_peer=from_peer,
            peer=self.socket.peer,
            live=self.session.is_live(time.monotonic_ns()),
            own_timestamp=self.endpoint.signing_timestamp,
        )
        self.gate.count_result(start, result, reason, sender)
        if result == mav.MAV_RESULT_ACCEPTED and not (self.gate.is_current(start) and from_peer):
            self._begin(start, sender)
        replies: list[mav.MAVLink_message] = []
        if reason:
            replies += session_messages.statustext_messages(
                mav.MAV_SEVERITY_WARNING, f"session refused: {reason}"
            )
        replies.append(
            session_messages.ack_message(
                session_messages.SESSION_START, result, start.session_id, codec.SIMULATOR
            )
        )
        self.socket.send_to(b"".join(self.endpoint.encode(m) for m in replies), sender)
        return []

    def _begin(self, start: session_messages.SessionStart, sender: Address) -> None:
        self.gate.accept(start)
        self.endpoint.use_session_link(start.link_id, start.start_timestamp)
        if self.options.listen is not None and sender != self.socket.peer:
            self._move_peer(sender)
        self.session.begin(
            time.monotonic_ns(),
            mode=start.mode,
            control_period_us=start.control_period_us,
            start_time_us=start.start_time_ms * US_PER_MS,
        )
        LOG.info(
            "flight session %d from %s: %s, period %g ms, from t = %.3f s%s",
            start.session_id,
            _name(sender),
            start.mode,
            start.control_period_us / US_PER_MS,
            start.start_time_ms / 1000.0,
            f", signed with link id {start.link_id}" if self.signing else "",
        )

    def _on_session_end(self, end: session_messages.SessionEnd, sender: Address) -> list:
        flying = self.session.flying
        result = self.gate.end(end, flying)
        if result == mav.MAV_RESULT_ACCEPTED:
            if flying:
                LOG.info(
                    "flight session %d ended by the simulator: disarmed, waiting for the next",
                    end.session_id,
                )
            self.session.end()
        return [
            session_messages.ack_message(
                session_messages.SESSION_END, result, end.session_id, codec.SIMULATOR
            )
        ]

    # -- answering ---------------------------------------------------------------------------
    def _answer(self, item, sender: Address | None) -> None:
        try:
            replies = self._dispatch(item, sender)
        except Exception as error:  # a bug must not take the link down; count, log
            self.handler_errors += 1
            LOG.error("error handling %s: %r", type(item).__name__, error)
            return
        if not replies:
            return
        datagram = b"".join(self.endpoint.encode(msg) for msg in replies)  # actuators first
        if isinstance(item, codec.Odometry) and self.session.hold_ns > 0:  # due at completion
            self._held.hold(self._received_ns + self.session.hold_ns, datagram)
        else:  # one datagram: one send here, one wake-up over there
            self.socket.send(datagram)

    def _dispatch(self, item, sender: Address | None) -> list:
        if isinstance(item, codec.Odometry):
            return self.session.on_odometry(item, time.monotonic_ns())
        if isinstance(item, setpoints.Setpoint):
            self.session.on_setpoint(item, time.monotonic_ns())
        elif isinstance(item, housekeeping.Timesync):
            return self.session.on_timesync(item, time.monotonic_ns())
        elif isinstance(item, session_messages.SessionStart):
            return self._on_session_start(item, sender)
        elif isinstance(item, session_messages.SessionEnd):
            return self._on_session_end(item, sender)
        elif isinstance(item, gain_messages.GainUpdate) and not item.answer:
            return self.session.set_gain(item.name, item.value)
        elif isinstance(item, session_messages.OtherCommand):
            self.gate.counters.commands_unsupported += 1
            return [
                session_messages.ack_message(
                    item.command, mav.MAV_RESULT_UNSUPPORTED, 0, codec.SIMULATOR
                )
            ]
        return []

    def summary(self) -> dict:
        """Counters of every layer, for the log line printed at exit."""
        return {
            "session": self.session.counters.as_dict(),
            "setpoints": self.session.setpoints.counters.as_dict(),
            "gate": self.gate.counters.as_dict(),
            "screen": self.screen.counters.as_dict(),
            "link": self.endpoint.counters.as_dict(),
            "udp": vars(self.socket.counters).copy(),
            "handler_errors": self.handler_errors,
            "blas_threads": blas_threads(),
            "timing": None if self.session.timed is None else self.session.timed.summary(),
            "compiled_steps": getattr(self.session.stepper, "compiled_steps", None),
        }

    def _housekeeping(self) -> None:
        for task in self.side_tasks:
            task.poll()
        if self.session.check_link(time.monotonic_ns()):
            self._send_heartbeat()
        elif time.monotonic() >= self._next_heartbeat_s:
            self._send_heartbeat()

    def _send_heartbeat(self) -> None:
        self._status = self.session.status
        self._next_heartbeat_s = time.monotonic() + housekeeping.HEARTBEAT_PERIOD_S
        if self.socket.peer is not None:
            self.socket.send(self.endpoint.encode(self.session.heartbeat()))


def _name(address: Address | None) -> str:
    return "(nobody)" if address is None else format_address(address)
