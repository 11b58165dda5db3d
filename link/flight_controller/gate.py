"""Who the controller process serves: which session starts it accepts, and what others get.

No sockets, no clocks of its own (callers pass `now`): the process asks, the gate decides and
counts. Rules (docs/mavlink.md §2, §5):

- A session is identified by its id and its first timestamp (param6/7, sent with or without
  signing). A session start is DENIED for another control period than the controller's; when
  it repeats a session accepted here before (a replay: same id and first timestamp, not a
  resend from the simulator served now); with signing, when it is not signed with the link id
  it announces, is signed before its own first timestamp, does not start after the newest
  session accepted here, or is stamped more than MAX_START_AGE_S from our clock. Without
  signing it is TEMPORARILY_REJECTED (busy) while another simulator's flight is live. A resend
  of the current session is ACCEPTED again.
- A HEARTBEAT from an address the process does not serve gets one back, at most one per second
  per address and HEARTBEAT_REPLY_BUDGET per second in all.
- Anything else from such an address is counted (other_address) and the address logged once
  (MAX_LOGGED_SOURCES addresses, then one line per SOURCES_LOG_PERIOD_S).
- A simulator without the handshake may begin a flight by its first message, except with
  signing, and except from an address that has sent a session start: a simulator that speaks
  the handshake flies only in an accepted session (its stragglers, and a replay of its
  packets, begin nothing).
"""

from __future__ import annotations

import logging
from collections import OrderedDict
from dataclasses import asdict, dataclass

from pymavlink.dialects.v20 import common as mav

from quadcosim.link.wire import session_messages
from quadcosim.link.wire.signing import SIGNING_TICKS_PER_S
from quadcosim.link.wire.udp import Address, format_address

LOG = logging.getLogger("quadcosim.link.controller")
STRANGER_MESSAGES = ("HEARTBEAT", "COMMAND_LONG", "ODOMETRY", "SET_POSITION_TARGET_LOCAL_NED")
"""What an address other than the simulator served may send: a HEARTBEAT (answered), a
session start or takeover, and the first message of a simulator without the handshake."""
SIGNED_STRANGER_MESSAGES = ("HEARTBEAT", "COMMAND_LONG")
"""With signing only the handshake begins a flight."""
MAX_START_AGE_S = 10.0
"""With signing, a session start stamped further than this from our clock is refused (a replay,
or clocks that differ by more: MAVLink signing assumes clocks roughly in step)."""
PERIOD_TOLERANCE_US = 1
HEARTBEAT_REPLY_PERIOD_S = 1.0
HEARTBEAT_REPLY_BUDGET = 20
"""HEARTBEAT replies per second to addresses other than the pinned simulator, in all."""
MAX_TRACKED_SOURCES = 64
MAX_REMEMBERED_SESSIONS = 1024
"""Sessions (id, first timestamp) remembered as flown, to refuse their replay."""
MAX_LOGGED_SOURCES = 16
SOURCES_LOG_PERIOD_S = 10.0


@dataclass
class GateCounters:
    """Who the process talked to besides its simulator, and what it did with session commands."""

    sessions_accepted: int = 0
    sessions_refused: int = 0
    """Session starts answered DENIED (wrong period, signature, a replay) or busy."""
    sessions_busy: int = 0
    """Session starts answered TEMPORARILY_REJECTED: another simulator's flight is live."""
    session_ends: int = 0
    other_address: int = 0
    """Items from an address other than the pinned simulator, dropped."""
    heartbeat_replies: int = 0
    """HEARTBEATs sent back to other addresses (rate-limited)."""
    peer_changes: int = 0
    commands_unsupported: int = 0

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


class SessionGate:
    """The admission rules of one controller process (see module doc).

    control_period_us: the period the controller was built for; signing: whether the link is
    signed; state_timeout_s: how long a silent flight stays live (for the busy message).
    """

    def __init__(self, control_period_us: int, *, signing: bool, state_timeout_s: float) -> None:
        self.control_period_us = control_period_us
        self.signing = signing
        self.state_timeout_s = state_timeout_s
        self.counters = GateCounters()
        self.current: session_messages.SessionStart | None = None
        """The session accepted last (None before one, and after its end)."""
        self._newest_start_timestamp = -1
        self._flown: OrderedDict[tuple[int, int], None] = OrderedDict()
        self._speakers: OrderedDict[Address, None] = OrderedDict()
        """Addresses that sent a session start (the newest MAX_TRACKED_SOURCES)."""
        self._replied: OrderedDict[Address, float] = OrderedDict()
        self._reply_window_s = -1.0
        self._replies_in_window = 0
        self._logged: set[Address] = set()
        self._unlogged = 0
        self._next_unlogged_log_s = 0.0

    # -- session commands --------------------------------------------------------------------
    def is_current(self, start: session_messages.SessionStart) -> bool:
        current = self.current
        return (
            current is not None
            and start.session_id == current.session_id
            and start.start_timestamp == current.start_timestamp
        )

    def decide(
        self,
        start: session_messages.SessionStart,
        *,
        from_peer: bool,
        peer: Address | None,
        live: bool,
        own_timestamp: int,
    ) -> tuple[int, str]:
        """(MAV_RESULT, reason) for a session start; the reason is '' when accepted.

        from_peer: it came from the simulator served now; live: that simulator's flight is on;
        own_timestamp: our signing clock now (10 µs units since 2015).
        """
        if self.is_current(start) and from_peer:
            return mav.MAV_RESULT_ACCEPTED, ""  # a resend: the ACK was lost
        if (start.session_id, start.start_timestamp) in self._flown:
            return mav.MAV_RESULT_DENIED, (
                f"session {start.session_id} (first timestamp {start.start_timestamp}) was "
                "flown here already: a replay?"
            )
        if abs(start.control_period_us - self.control_period_us) > PERIOD_TOLERANCE_US:
            return mav.MAV_RESULT_DENIED, (
                f"control period {start.control_period_us} us, but this controller runs at "
                f"{self.control_period_us} us (--control-period-s)"
            )
        if self.signing:
            return self._decide_signed(start, own_timestamp)
        if live and not from_peer:
            where = "another simulator" if peer is None else format_address(peer)
            return mav.MAV_RESULT_TEMPORARILY_REJECTED, (
                f"busy with the flight of {where}; retry once it ends or has been silent for "
                f"{self.state_timeout_s:g} s"
            )
        return mav.MAV_RESULT_ACCEPTED, ""

    def _decide_signed(
        self, start: session_messages.SessionStart, own_timestamp: int
    ) -> tuple[int, str]:
        signature = start.signature
        if start.link_id == 0 or signature is None or signature[0] != start.link_id:
            got = "unsigned" if signature is None else f"link id {signature[0]}"
            return mav.MAV_RESULT_DENIED, (
                f"a signed session needs a link id 1..255 and the start signed with it; got "
                f"link id {start.link_id}, packet {got}"
            )
        if signature[1] < start.start_timestamp:
            return mav.MAV_RESULT_DENIED, "the start is signed before its own start timestamp"
        if start.start_timestamp <= self._newest_start_timestamp:
            return mav.MAV_RESULT_DENIED, (
                "a session that starts before the newest one accepted here (a replay?)"
            )
        age_s = (own_timestamp - start.start_timestamp) / SIGNING_TICKS_PER_S
        if abs(age_s) > MAX_START_AGE_S:
            return mav.MAV_RESULT_DENIED, (
                f"session start stamped {age_s:+.1f} s from this clock (more than "
                f"{MAX_START_AGE_S:g} s: a replay, or clocks that differ)"
            )
        return mav.MAV_RESULT_ACCEPTED, ""

    def count_result(
        self, start: session_messages.SessionStart, result: int, reason: str, sender
    ) -> None:
        """Count (and, when refused, log) the answer given to a session start."""
        if result == mav.MAV_RESULT_ACCEPTED:
            return
        self.counters.sessions_refused += 1
        if result == mav.MAV_RESULT_TEMPORARILY_REJECTED:
            self.counters.sessions_busy += 1
        else:
            LOG.warning(
                "refused session %d from %s: %s", start.session_id, format_address(sender), reason
            )

    def accept(self, start: session_messages.SessionStart) -> None:
        """A new session begins."""
        self.counters.sessions_accepted += 1
        self.current = start
        self._newest_start_timestamp = max(self._newest_start_timestamp, start.start_timestamp)
        if start.start_timestamp:  # 0: a simulator that stamps no sessions; nothing to tell
            self._flown[(start.session_id, start.start_timestamp)] = None
            while len(self._flown) > MAX_REMEMBERED_SESSIONS:
                self._flown.popitem(last=False)

    def end(self, end: session_messages.SessionEnd, flying: bool) -> int:
        """The MAV_RESULT for a session end from the simulator served now."""
        if self.current is None or end.session_id != self.current.session_id:
            return mav.MAV_RESULT_DENIED
        if flying:
            self.counters.session_ends += 1
        self.current = None
        return mav.MAV_RESULT_ACCEPTED

    def implicit_policy(self, sender: Address) -> tuple[bool, str]:
        """(may a message from sender begin a flight without the handshake, why not)."""
        if self.signing:
            return False, (
                "with signing, a flight starts with the session handshake (docs/mavlink.md §5)"
            )
        if sender in self._speakers:
            return False, (
                f"the simulator at {format_address(sender)} speaks the session handshake: its "
                "packets fly only in an accepted session"
            )
        return True, ""

    def heard_session_start(self, sender: Address) -> None:
        """sender speaks the session handshake: its data never begins a flight by itself."""
        self._speakers[sender] = None
        self._speakers.move_to_end(sender)
        while len(self._speakers) > MAX_TRACKED_SOURCES:
            self._speakers.popitem(last=False)

    # -- others ------------------------------------------------------------------------------
    def may_reply_heartbeat(self, sender: Address, now_s: float) -> bool:
        """Whether a newcomer's HEARTBEAT gets one back now (and count it if so)."""
        last = self._replied.get(sender)
        if last is not None and now_s - last < HEARTBEAT_REPLY_PERIOD_S:
            return False
        if now_s - self._reply_window_s >= 1.0:
            self._reply_window_s, self._replies_in_window = now_s, 0
        if self._replies_in_window >= HEARTBEAT_REPLY_BUDGET:
            return False
        self._replies_in_window += 1
        self._replied[sender] = now_s
        self._replied.move_to_end(sender)
        while len(self._replied) > MAX_TRACKED_SOURCES:
            self._replied.popitem(last=False)
        self.counters.heartbeat_replies += 1
        return True

    def count_other(self, sender: Address, peer: Address | None, now_s: float) -> None:
        """A packet from another address: counted, the address logged once (bounded)."""
        self.counters.other_address += 1
        self.note_other(sender, peer, now_s)

    def note_other(self, sender: Address, peer: Address | None, now_s: float) -> None:
        """Log the address of something ignored from another address, once (bounded)."""
        if sender in self._logged:
            return
        if len(self._logged) < MAX_LOGGED_SOURCES:
            self._logged.add(sender)
            serving = (
                "no flight has begun"
                if peer is None
                else f"serving the simulator at {format_address(peer)}"
            )
            LOG.warning(
                "ignoring packets from %s: %s (counted as other_address, or by the screen "
                "when dropped unparsed; logged once per address)",
                format_address(sender),
                serving,
            )
            return
        self._unlogged += 1
        if now_s >= self._next_unlogged_log_s:
            self._next_unlogged_log_s = now_s + SOURCES_LOG_PERIOD_S
            LOG.warning(
                "ignoring packets from more addresses (%d so far from addresses not logged)",
                self._unlogged,
            )


def stranger_messages(signing: bool) -> tuple[str, ...]:
    """The message types an address other than the simulator served may send (StrangerScreen's
    allow-list), with or without signing."""
    return SIGNED_STRANGER_MESSAGES if signing else STRANGER_MESSAGES
