"""Who answers the simulator: the controller served now, a restarted one, or an echo of the past.

What identifies a restarted controller (docs/mavlink.md §5):

- From a new address (a spawned controller restarted: a new socket): a valid HEARTBEAT, once
  the controller served now has been silent for PEER_SILENCE_S (a running controller sends one
  at least every HEARTBEAT_PERIOD_S). A HEARTBEAT from elsewhere while it still talks is a
  replay or an intruder, and ignored.
- On the same address (an external controller restarted on its port): a HEARTBEAT in
  MAV_STATE_STANDBY after the controller flew this session, i.e. it answered the latest session
  start (or the flight has none), then answered a step, then reported ACTIVE or CRITICAL.
  HEARTBEATs before that belong to an earlier flight (another simulator's, a replayed one, or
  ours before our latest session start, which the controller answers with STANDBY until its
  first step) and say nothing about this one; so does their CRITICAL.

With signing a replayed HEARTBEAT never gets this far: its timestamp is older than the newest
one of its stream. No sockets, no clocks of its own (callers pass `now_ns`).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from quadcosim.link.wire.housekeeping import HEARTBEAT_PERIOD_S
from quadcosim.units import NS_PER_S

PEER_SILENCE_S = 1.5 * HEARTBEAT_PERIOD_S
"""A controller silent this long is taken to be gone: another address may take its place."""
FLYING_STATES = (mav.MAV_STATE_ACTIVE, mav.MAV_STATE_CRITICAL)


class PeerWatch:
    """What the controller served now said, and whether it restarted (see module doc)."""

    def __init__(self) -> None:
        self.status: int | None = None
        """MAV_STATE of the controller's latest HEARTBEAT; None before one arrived."""
        self._heard_ns: int | None = None
        self._settled = False
        self._answered = False
        self._flew = False

    def new_peer(self) -> None:
        """Another controller answers from now on: nothing is known of it yet."""
        self.status = None
        self._answered = self._flew = False

    def session_started(self) -> None:
        """A session start went out: the controller's state before its answer is not ours."""
        self._settled = self._answered = self._flew = False

    def session_settled(self) -> None:
        """The controller answered the latest session start (or the flight goes on without)."""
        self._settled = True

    def heard(self, now_ns: int) -> None:
        """Something valid came from the controller served now, at now_ns (monotonic)."""
        self._heard_ns = now_ns

    def answered(self) -> None:
        """The controller answered a step (HIL_ACTUATOR_CONTROLS)."""
        if self._settled:
            self._answered = True

    def may_take_over(self, now_ns: int) -> bool:
        """Whether a HEARTBEAT from a new address may make it the controller served now."""
        return self._heard_ns is None or now_ns - self._heard_ns >= PEER_SILENCE_S * NS_PER_S

    def heartbeat(self, status: int) -> tuple[bool, bool]:
        """(restarted, entered its failsafe) for a HEARTBEAT of the controller served now."""
        restarted = status == mav.MAV_STATE_STANDBY and self._flew
        failsafe = status == mav.MAV_STATE_CRITICAL and self._answered and self.status != status
        if restarted:
            self._answered = self._flew = False
        elif status in FLYING_STATES and self._answered:
            self._flew = True
        self.status = status
        return restarted, failsafe
