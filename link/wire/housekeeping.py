"""HEARTBEAT (presence, 1 Hz both ways) and TIMESYNC (round-trip time, clock offset) messages."""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

from quadcosim.link.wire.codec import ARMED_MODE, HIL_MODE, Identity
from quadcosim.registry import ALL_CONTROLLER_NAMES

HEARTBEAT_PERIOD_S = 1.0
HEARTBEAT_MAVLINK_VERSION = 3
"""HEARTBEAT.mavlink_version: fixed at 3 by the MAVLink spec."""
CONTROLLER_KINDS = ALL_CONTROLLER_NAMES
"""HEARTBEAT.custom_mode of the controller = 1 + index in this tuple (1..4 the paper's, 5..7
the offset-free ones); 0 = not said."""


@dataclass(frozen=True, slots=True)
class Heartbeat:
    """HEARTBEAT content: who sent it and in what state (status is a MAV_STATE value)."""

    system_id: int
    component_id: int
    mav_type: int
    status: int
    armed: bool
    controller_kind: str | None


def heartbeat_message(
    identity: Identity,
    status: int = mav.MAV_STATE_ACTIVE,
    armed: bool = False,
    controller_kind: str | None = None,
) -> mav.MAVLink_heartbeat_message:
    """HEARTBEAT for `identity`; a controller names its kind (CONTROLLER_KINDS) in custom_mode."""
    if controller_kind is None:
        custom_mode = 0
    elif controller_kind in CONTROLLER_KINDS:
        custom_mode = 1 + CONTROLLER_KINDS.index(controller_kind)
    else:
        raise ValueError(
            f"controller_kind must be one of {CONTROLLER_KINDS}, got {controller_kind!r}"
        )
    base_mode = HIL_MODE | (ARMED_MODE if armed else 0)
    if custom_mode:
        base_mode |= mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    return mav.MAVLink_heartbeat_message(
        identity.mav_type,
        identity.autopilot,
        base_mode,
        custom_mode,
        status,
        HEARTBEAT_MAVLINK_VERSION,
    )


def heartbeat_from_message(msg: mav.MAVLink_heartbeat_message) -> Heartbeat:
    """Heartbeat from HEARTBEAT; a custom_mode outside 1..7 (someone else's controller, with
    modes of its own) names no kind: controller_kind None."""
    kind = None
    if msg.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and msg.custom_mode:
        if msg.custom_mode <= len(CONTROLLER_KINDS):
            kind = CONTROLLER_KINDS[msg.custom_mode - 1]
    return Heartbeat(
        msg.get_srcSystem(),
        msg.get_srcComponent(),
        msg.type,
        msg.system_status,
        bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED),
        kind,
    )


@dataclass(frozen=True, slots=True)
class Timesync:
    """TIMESYNC content [ns]: a request has tc1 = 0; a response mirrors ts1 and fills tc1."""

    tc1_ns: int
    ts1_ns: int

    @property
    def is_request(self) -> bool:
        return self.tc1_ns == 0


@dataclass(frozen=True, slots=True)
class TimesyncSample:
    """One measurement: round-trip time and offset = peer clock - own clock [ns]."""

    rtt_ns: int
    offset_ns: float


def timesync_request(now_ns: int) -> mav.MAVLink_timesync_message:
    """TIMESYNC request stamped with the requester's clock now_ns (> 0)."""
    if now_ns <= 0:
        raise ValueError(f"TIMESYNC request needs a clock reading > 0 ns, got {now_ns}")
    return mav.MAVLink_timesync_message(0, int(now_ns))


def timesync_response(request: Timesync, now_ns: int) -> mav.MAVLink_timesync_message:
    """TIMESYNC response to `request`: tc1 = responder's clock now_ns, ts1 mirrored."""
    if not request.is_request:
        raise ValueError(f"only a request (tc1 = 0) is answered, got tc1 = {request.tc1_ns}")
    if now_ns <= 0:
        raise ValueError(f"TIMESYNC response needs a clock reading > 0 ns, got {now_ns}")
    return mav.MAVLink_timesync_message(int(now_ns), request.ts1_ns)


def timesync_from_message(msg: mav.MAVLink_timesync_message) -> Timesync:
    """Timesync from TIMESYNC."""
    return Timesync(int(msg.tc1), int(msg.ts1))


def timesync_sample(response: Timesync, now_ns: int) -> TimesyncSample:
    """RTT and offset from a response to our request that arrived at our clock now_ns.

    rtt = now - ts1; offset = tc1 - (ts1 + now) / 2, assuming symmetric delays.
    """
    if response.is_request:
        raise ValueError("timesync_sample needs a response (tc1 != 0), got a request")
    rtt_ns = int(now_ns) - response.ts1_ns
    if rtt_ns < 0:
        raise ValueError(f"TIMESYNC response from the future: ts1 {response.ts1_ns} > now {now_ns}")
    return TimesyncSample(rtt_ns, response.tc1_ns - (response.ts1_ns + int(now_ns)) / 2.0)
