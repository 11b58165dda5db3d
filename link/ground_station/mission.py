"""The scenario's reference as the vehicle's mission: waypoints a ground station downloads.

The reference trajectory sampled over the flight (at most MAX_WAYPOINTS, evenly in time, the
first at t = 0 and the last at the end) as MAV_CMD_NAV_WAYPOINT items in
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (lat/lon [degE7], height above home [m]). Only the download
half of the mission protocol is served; the mission is the scenario's, so an upload or a clear
is refused (MISSION_ACK DENIED). Fence and rally lists are empty.
"""

from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import common as mav

from quadcosim.link.ground_station.geodetic import Geodetic, enu_to_geodetic

MAX_WAYPOINTS = 50


def reference_waypoints(
    trajectory: object, duration_s: float, home: Geodetic
) -> tuple[Geodetic, ...]:
    """The reference's points (trajectory.sample over [0, duration_s]) on Earth about home."""
    times = np.linspace(0.0, duration_s, MAX_WAYPOINTS)
    positions = np.atleast_2d(trajectory.sample(times).position_m)
    if positions.shape[0] == 1:
        positions = np.repeat(positions, len(times), axis=0)
    points = [enu_to_geodetic(float(x), float(y), float(z), home) for x, y, z in positions]
    unique = [p for i, p in enumerate(points) if i == 0 or p != points[i - 1]]
    return tuple(unique)


def mission_item(
    waypoints: tuple[Geodetic, ...], seq: int, home: Geodetic, target: tuple[int, int]
) -> mav.MAVLink_message:
    """MISSION_ITEM_INT `seq` of the mission, for the ground station at `target`."""
    point = waypoints[seq]
    return mav.MAVLink_mission_item_int_message(
        target[0],
        target[1],
        seq,
        mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mav.MAV_CMD_NAV_WAYPOINT,
        int(seq == 0),
        1,
        0.0,
        0.0,
        0.0,
        float("nan"),
        round(point.lat_deg * 1e7),
        round(point.lon_deg * 1e7),
        point.alt_m - home.alt_m,
        mav.MAV_MISSION_TYPE_MISSION,
    )


def mission_answer(
    msg: mav.MAVLink_message, waypoints: tuple[Geodetic, ...], home: Geodetic
) -> list[mav.MAVLink_message]:
    """The answer to a mission-protocol message (empty: none is due, e.g. the final ACK)."""
    kind, target = msg.get_type(), (msg.get_srcSystem(), msg.get_srcComponent())
    mission_type = getattr(msg, "mission_type", mav.MAV_MISSION_TYPE_MISSION)
    ours = mission_type == mav.MAV_MISSION_TYPE_MISSION
    if kind == "MISSION_REQUEST_LIST":
        count = len(waypoints) if ours else 0
        return [mav.MAVLink_mission_count_message(*target, count, mission_type)]
    if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
        if ours and 0 <= msg.seq < len(waypoints):
            return [mission_item(waypoints, msg.seq, home, target)]
        return [
            mav.MAVLink_mission_ack_message(*target, mav.MAV_MISSION_INVALID_SEQUENCE, mission_type)
        ]
    if kind in ("MISSION_COUNT", "MISSION_CLEAR_ALL"):
        return [mav.MAVLink_mission_ack_message(*target, mav.MAV_MISSION_DENIED, mission_type)]
    return []


MISSION_MESSAGES = frozenset(
    {
        "MISSION_REQUEST_LIST",
        "MISSION_REQUEST_INT",
        "MISSION_REQUEST",
        "MISSION_COUNT",
        "MISSION_CLEAR_ALL",
    }
)
"""What mission_answer answers."""
