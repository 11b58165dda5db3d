"""The simulator's end of the link: socket, screening endpoint, controller peer, housekeeping.

Peer rules. With a fixed controller endpoint (someone else's controller) only datagrams from it
are accepted. Without one (a controller we spawned, which connects to us) the peer is learned
from a valid HEARTBEAT of the controller's system id; a datagram from another address gets a
header check and a rate budget before it is decoded (StrangerScreen: a HEARTBEAT of the
controller's system id, or dropped unparsed and counted), and its valid HEARTBEAT re-learns the
peer once the current one has gone silent (a restarted controller; PeerWatch). Other packets
from other addresses are dropped and counted. A peer change, or a restart on the same address
(PeerWatch), marks the peer changed until take_peer_changed() reads it: the transport then
resends the setpoint window. Answers go to the handler given at
construction, DEBUG_FLOAT_ARRAY internals to `internals` (PeerInternals); TIMESYNC answers
become RTT / offset samples. Events (peer changes) carry the step at_step() last set.

Sessions (docs/mavlink.md §5): start_session() sends a session start with a fresh id (and, with
signing, a fresh link id and start timestamp, which this side signs with from then on); the
controller's COMMAND_ACK sets `session_result`. Once accepted, with signing, only the
controller's packets of that session pass (another link id or an older timestamp: a replay).
STATUSTEXT from the controller is logged as a `controller-says` event.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections import OrderedDict
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mav

from quadcosim.link.simulator.internals import PeerInternals
from quadcosim.link.simulator.link_stats import LinkStats
from quadcosim.link.simulator.peer_watch import PeerWatch
from quadcosim.link.simulator.timings import PeerTimings
from quadcosim.link.wire import codec, housekeeping, session_messages, step_codec
from quadcosim.link.wire.endpoint import MavlinkEndpoint, PacketRecorder
from quadcosim.link.wire.gain_messages import GainUpdate
from quadcosim.link.wire.rejections import Rejections
from quadcosim.link.wire.screen import StrangerScreen
from quadcosim.link.wire.signing import SigningConfig, signing_timestamp_now
from quadcosim.link.wire.step_packets import Outgoing
from quadcosim.link.wire.timing_message import ControllerTiming
from quadcosim.link.wire.udp import DEFAULT_HOST, Address, UdpSocket, format_address
from quadcosim.units import NS_PER_S

LOG = logging.getLogger("quadcosim.link")
SIMULATOR_ACCEPTS = (
    "HIL_ACTUATOR_CONTROLS",
    "DEBUG_FLOAT_ARRAY",
    "HEARTBEAT",
    "TIMESYNC",
    "COMMAND_ACK",
    "STATUSTEXT",
    "PARAM_VALUE",
)
MAX_STATUSTEXT_EVENTS = 20
"""STATUSTEXT lines of the controller recorded as events (later ones are only counted)."""
MAX_TIMESYNC_PENDING = 8

AnswerHandler = Callable[[codec.ActuatorControls, int], None]


class SimulatorLink:
    """Socket + endpoint + peer + HEARTBEAT/TIMESYNC of the simulator (no threads)."""

    def __init__(
        self,
        remote: Address | None,
        stats: LinkStats,
        on_answer: AnswerHandler,
        *,
        signing: SigningConfig | None = None,
        recorder: PacketRecorder | None = None,
        heartbeat_period_s: float = housekeeping.HEARTBEAT_PERIOD_S,
        timesync_period_s: float = 0.1,
        rejections: Rejections | None = None,
    ) -> None:
        self.stats = stats
        self.remote = remote
        self.endpoint = MavlinkEndpoint(
            codec.SIMULATOR,
            codec.CONTROLLER.system_id,
            signing=signing,
            accept_types=SIMULATOR_ACCEPTS,
            recorder=recorder,
            rejections=rejections,
        )
        self.session: session_messages.SessionStart | None = None
        """The latest session start sent (None: none yet)."""
        self.session_result: int | None = None
        """MAV_RESULT of the controller's COMMAND_ACK to it; None before one came."""
        self.sessionless = False
        """The controller answered no session start: the flight goes on without one."""
        self.statustext: list[str] = []
        """What the controller said in STATUSTEXT (the newest last; bounded)."""
        self.socket = UdpSocket((DEFAULT_HOST, 0), remote=remote, learn_peer=False)
        self.heartbeat_period_s = heartbeat_period_s
        self.timesync_period_s = timesync_period_s
        self.internals = PeerInternals()
        self.timings = PeerTimings()
        self.watch = PeerWatch()
        self.screen = StrangerScreen(codec.CONTROLLER.system_id, ("HEARTBEAT",))
        """Datagrams from addresses other than the controller's (a spawned one's socket only:
        with a fixed endpoint the socket drops them)."""
        self._on_answer = on_answer
        self.on_gain: Callable[[GainUpdate], None] | None = None
        """Hears the controller's PARAM_VALUE (gain_forward.GainForward sets it)."""
        self._peer_changed = False
        self._foreign_address = 0
        self._step = 0
        self._t_s = 0.0
        self.session_ended = False
        self._statustext_joiner = session_messages.StatusTextJoiner()
        self._timesync_pending: OrderedDict[int, bool] = OrderedDict()
        self._next_heartbeat_ns = 0
        self._next_timesync_ns = 0

    # -- lifecycle ---------------------------------------------------------------------------
    def open(self) -> None:
        """Open the socket; the compiled step codec is built or loaded now, not at a step."""
        step_codec.load_library()
        self.socket.open()

    def close(self) -> None:
        self.socket.close()

    @property
    def address(self) -> Address:
        """Where this side listens (a spawned controller connects here)."""
        return self.socket.address

    @property
    def is_open(self) -> bool:
        return self.socket.is_open

    @property
    def peer(self) -> Address | None:
        return self.socket.peer

    # -- state the transport reads and sets --------------------------------------------------
    def at_step(self, step: int, t_s: float) -> None:
        """The step (and its time [s]) the flight is at, for the events this link logs."""
        self._step, self._t_s = step, t_s

    def event(self, kind: str, message: str, level: int = logging.WARNING) -> None:
        """Record and log an event at the current step."""
        self.stats.event(kind, self._step, self._t_s, message, level)

    @property
    def peer_status(self) -> int | None:
        """MAV_STATE of the controller's latest HEARTBEAT; None before one arrived."""
        return self.watch.status

    @property
    def peer_changed(self) -> bool:
        """A new (or restarted) controller answers, and take_peer_changed() has not cleared it."""
        return self._peer_changed

    def take_peer_changed(self) -> bool:
        """Whether the peer changed since the last call; clears it."""
        changed, self._peer_changed = self._peer_changed, False
        return changed

    @property
    def foreign_address(self) -> int:
        """Items dropped because they came from an address other than the peer."""
        return self._foreign_address

    def counters_report(self, lost_steps: int) -> dict:
        """Packet totals and the counters of the endpoint and the socket (the link report)."""
        counters = self.endpoint.counters
        screened = self.screen.counters.bad_header + self.screen.counters.over_budget
        return {
            "packets": {
                "sent": counters.packets_sent,
                "accepted": counters.packets_accepted,
                "rejected": counters.dropped + self._foreign_address + screened,
                "lost": lost_steps,
            },
            "link_counters": counters.as_dict(),
            "udp_counters": vars(self.socket.counters).copy(),
            "screen_counters": self.screen.counters.as_dict(),
            "foreign_address": self._foreign_address,
        }

    # -- sessions ----------------------------------------------------------------------------
    def start_session(self, mode: str, control_period_us: int, start_time_us: int) -> None:
        """Send a session start for a new session from start_time_us [µs] (see module doc)."""
        signing = self.endpoint.signing_enabled
        link_id = session_messages.new_link_id() if signing else 0
        timestamp = self.endpoint.signing_timestamp if signing else signing_timestamp_now()
        self.session = session_messages.SessionStart(
            session_messages.new_session_id(),
            mode,
            control_period_us,
            session_messages.time_ms_of_us(start_time_us),
            link_id,
            timestamp,
        )
        self.session_result = None
        self.watch.session_started()
        if self.sessionless:  # no ACK will come to tell its answers from earlier ones
            self.watch.session_settled()
        self.endpoint.session_link = None  # the controller's packets of the new session pass
        self.endpoint.use_session_link(link_id, timestamp, accept_only=False)
        self.send(session_messages.session_start_message(self.session, codec.CONTROLLER))

    def resend_session(self) -> None:
        """The session start again (its ACK may have been lost): confirmation counts up."""
        start = self.session
        if start is None:
            return
        self.session = start = dataclasses.replace(
            start, confirmation=min(start.confirmation + 1, 255)
        )
        self.send(session_messages.session_start_message(start, codec.CONTROLLER))

    def end_session(self) -> None:
        """Tell the controller the flight is over (it disarms and waits for the next)."""
        if self.session is not None and self.session_result == mav.MAV_RESULT_ACCEPTED:
            end = session_messages.SessionEnd(self.session.session_id)
            self.send(session_messages.session_end_message(end, codec.CONTROLLER))

    def fly_without_session(self) -> None:
        """The controller answered no session start (one that knows none): fly without."""
        self.sessionless = True
        self.watch.session_settled()

    @property
    def session_accepted(self) -> bool:
        return self.session_result == mav.MAV_RESULT_ACCEPTED

    def _on_ack(self, ack: session_messages.CommandAck) -> None:
        start = self.session
        if start is None:
            return
        if ack.session_id != start.session_id and (
            ack.session_id != 0 or ack.result == mav.MAV_RESULT_ACCEPTED
        ):
            return  # another session's answer; 0 only from one that knows no sessions
        if ack.command == session_messages.SESSION_END:
            self.session_ended = ack.result == mav.MAV_RESULT_ACCEPTED
            return
        if ack.command != session_messages.SESSION_START or self.session_result == ack.result:
            return
        self.session_result = ack.result
        if ack.result != mav.MAV_RESULT_TEMPORARILY_REJECTED:
            self.watch.session_settled()
        if ack.result == mav.MAV_RESULT_ACCEPTED:
            self.endpoint.use_session_link(start.link_id, start.start_timestamp)
            self.event(
                "session",
                f"session {start.session_id} accepted: {start.mode}, period "
                f"{start.control_period_us / 1000:g} ms"
                + (f", signed with link id {start.link_id}" if start.link_id else ""),
                logging.INFO,
            )

    def _on_statustext(self, part: session_messages.StatusText) -> None:
        text = self._statustext_joiner.add(part)
        if text is None:
            return
        self.statustext.append(text)
        del self.statustext[:-MAX_STATUSTEXT_EVENTS]
        self.stats.statustexts += 1
        if self.stats.statustexts <= MAX_STATUSTEXT_EVENTS:
            self.event("controller-says", text, logging.INFO)

    # -- sending -----------------------------------------------------------------------------
    def send(self, msg: Outgoing) -> int:
        """Pack and send msg to the controller; returns the monotonic send time [ns]."""
        if self.socket.peer is None:
            return time.monotonic_ns()
        packet = self.endpoint.encode(msg)
        now_ns = time.monotonic_ns()
        self.socket.send(packet)
        return now_ns

    def heartbeat(self) -> None:
        """Send our HEARTBEAT now (also used to reach an external controller first)."""
        self._next_heartbeat_ns = time.monotonic_ns() + int(self.heartbeat_period_s * NS_PER_S)
        self.send(housekeeping.heartbeat_message(codec.SIMULATOR))

    def housekeeping(self) -> None:
        """HEARTBEAT when due."""
        if time.monotonic_ns() >= self._next_heartbeat_ns:
            self.heartbeat()

    def timesync_probe(self, wait_s: float, spin_s: float) -> None:
        """When due, ask for TIMESYNC and wait up to wait_s for the answer (off the step path)."""
        now_ns = time.monotonic_ns()
        if now_ns < self._next_timesync_ns or self.socket.peer is None:
            return
        self._next_timesync_ns = now_ns + int(self.timesync_period_s * NS_PER_S)
        self._timesync_pending[now_ns] = True
        while len(self._timesync_pending) > MAX_TIMESYNC_PENDING:
            self._timesync_pending.popitem(last=False)
        self.send(housekeeping.timesync_request(now_ns))
        self.pump(wait_s, spin_s, lambda: now_ns not in self._timesync_pending)

    # -- receiving ---------------------------------------------------------------------------
    def pump(self, timeout_s: float, spin_s: float, done: Callable[[], bool]) -> bool:
        """Receive and dispatch until done() is true or timeout_s passed; returns done()."""
        deadline = time.perf_counter() + timeout_s
        while not done():
            remaining = deadline - time.perf_counter()
            if remaining <= 0.0:
                return done()
            received = self.socket.wait_from(remaining, spin_s)
            if received is not None:
                self.handle_datagram(*received)
        return True

    def handle_datagram(self, data: bytes, sender: Address, arrival_ns: int | None = None) -> None:
        """Screen one datagram and dispatch its items; never raises on its content.

        arrival_ns: when it arrived (monotonic; None: now)."""
        arrival_ns = time.monotonic_ns() if arrival_ns is None else arrival_ns
        stranger = sender != self.socket.peer
        if stranger and not self.screen.admit(data, sender, arrival_ns / NS_PER_S):
            self._note_foreign(sender, "screened", "dropped unparsed")
            return
        items = self.endpoint.decode(data)
        if not items:
            return
        if stranger:
            heartbeats = [i for i in items if isinstance(i, housekeeping.Heartbeat)]
            if self.remote is not None or not heartbeats:
                self._foreign_address += len(items)
                self._note_foreign(sender, "foreign_address", "")
                return
            if not self.watch.may_take_over(arrival_ns):
                self._foreign_address += len(items)
                self._note_foreign(
                    sender, "foreign_address", "a HEARTBEAT while that one still talks: a replay?"
                )
                return
            self._learn_peer(sender, heartbeats[0])
        self.watch.heard(arrival_ns)
        for item in items:
            if isinstance(item, codec.ActuatorControls):
                self.watch.answered()
                self._on_answer(item, arrival_ns)
            elif isinstance(item, codec.ControllerInternals):
                self.internals.keep(item)
            elif isinstance(item, ControllerTiming):
                self.timings.keep(item)
            elif isinstance(item, housekeeping.Heartbeat):
                self._peer_heartbeat(item)
            elif isinstance(item, housekeeping.Timesync):
                self._timesync(item, arrival_ns)
            elif isinstance(item, session_messages.CommandAck):
                self._on_ack(item)
            elif isinstance(item, session_messages.StatusText):
                self._on_statustext(item)
            elif isinstance(item, GainUpdate) and item.answer and self.on_gain is not None:
                self.on_gain(item)

    def _note_foreign(self, sender: Address, reason: str, why: str) -> None:
        peer = self.socket.peer
        self.endpoint.rejections.note(
            reason,
            None,
            f"from {format_address(sender)}, but the controller is at "
            f"{format_address(peer) if peer else '(unknown)'}" + (f": {why}" if why else ""),
        )

    def _learn_peer(self, sender: Address, heartbeat: housekeeping.Heartbeat) -> None:
        old = self.socket.peer
        self.socket.peer = sender
        self._peer_changed = True
        self.watch.new_peer()
        self.internals.new_peer()
        self.event(
            "peer",
            f"controller {heartbeat.controller_kind or '?'} at "
            f"{format_address(sender)}" + ("" if old is None else f" (was {format_address(old)})"),
            logging.INFO if old is None else logging.WARNING,
        )

    def _peer_heartbeat(self, heartbeat: housekeeping.Heartbeat) -> None:
        restarted, failsafe = self.watch.heartbeat(heartbeat.status)
        if restarted:
            self._peer_changed = True
            self.event("peer", "controller restarted (HEARTBEAT STANDBY after flying this session)")
        if failsafe:
            self.event(
                "controller-failsafe", "controller reports MAV_STATE_CRITICAL (its failsafe)"
            )

    def _timesync(self, sync: housekeeping.Timesync, arrival_ns: int) -> None:
        if sync.is_request:
            if sync.ts1_ns > 0:
                self.send(housekeeping.timesync_response(sync, time.monotonic_ns()))
            return
        if self._timesync_pending.pop(sync.ts1_ns, False):
            sample = housekeeping.timesync_sample(sync, arrival_ns)
            self.stats.timesync_rtt_ns.append(sample.rtt_ns)
            self.stats.timesync_offset_ns.append(sample.offset_ns)
