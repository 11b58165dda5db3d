"""What a ground station asks the vehicle, and the answers the MAVLink protocols define.

Answered (docs/mavlink.md §9): COMMAND_LONG / COMMAND_INT with COMMAND_ACK (REQUEST_MESSAGE of
any message the vehicle sends, REQUEST_AUTOPILOT_CAPABILITIES, GET_HOME_POSITION,
SET_MESSAGE_INTERVAL / GET_MESSAGE_INTERVAL; arming, mode changes, takeoff, land and return
DENIED; the rest UNSUPPORTED); the parameter protocol; the mission download; TIMESYNC; FTP with a
NAK at once (not served). A PARAM_SET the stream does not forward to the controller (it does
for a setting that may change in flight, in real time) is refused with the value unchanged and
a STATUSTEXT saying why (refusal).
Nothing here reaches the flight: the answers are built from what the stream saw.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mav

from quadcosim.controller.retune import fixed_reason
from quadcosim.link.ground_station import mission
from quadcosim.link.ground_station.geodetic import Geodetic
from quadcosim.link.ground_station.vehicle_messages import BUILDERS, STREAM_HZ, Snapshot
from quadcosim.link.wire import session_messages
from quadcosim.link.wire.parameters import (
    Parameter,
    config_field,
    param_index,
    param_value_message,
)

REFUSED_COMMANDS = (
    mav.MAV_CMD_COMPONENT_ARM_DISARM,
    mav.MAV_CMD_DO_SET_MODE,
    mav.MAV_CMD_NAV_TAKEOFF,
    mav.MAV_CMD_NAV_LAND,
    mav.MAV_CMD_NAV_RETURN_TO_LAUNCH,
)
"""Commands that would fly the vehicle: DENIED (its controller flies it, not the station)."""
PARAM_LIST_PERIOD_S = 1.0
"""At most one PARAM_REQUEST_LIST a second is answered (a flood of them would have the vehicle
send its whole list each time); PARAM_REQUEST_READ fetches what a station missed."""
MIN_INTERVAL_S = 0.01
"""SET_MESSAGE_INTERVAL is capped at 100 Hz of wall time, whatever is asked."""
FTP_NAK = 129
FTP_ERROR_UNKNOWN_COMMAND = 7
FTP_PAYLOAD_BYTES = 251
PARAM_SET_REFUSAL = {
    "inproc": "an in-process flight stays reproducible",
    "lockstep": "a lockstep flight stays reproducible",
    "realtime": "the controller cannot be reached to change it",
    "controller": "the controller process's gains are fixed when it starts (--config-json)",
}
"""Why PARAM_SET leaves a value unchanged, by transport (real time: for a setting that may
change in flight; refusal() says why for the others)."""
SCENARIO_REFUSAL = "a scenario value, fixed for the flight"


def refusal(mode: str, source: str) -> str:
    """Why a PARAM_SET of the parameter read from `source` (parameters.PARAMETER_SOURCES) is
    answered with its value unchanged in a flight of transport `mode`."""
    if mode == "realtime":
        field = config_field(source)
        if field is None:
            return SCENARIO_REFUSAL
        why = fixed_reason(field[0])
        if why is not None:
            return why
    return PARAM_SET_REFUSAL.get(mode, "it is not served")


@dataclass
class VehicleData:
    """What the answers are built from: the flight's parameters, mission and home (None: the
    controller process, which knows no scenario)."""

    home: Geodetic | None
    parameters: tuple[Parameter, ...] = ()
    waypoints: tuple[Geodetic, ...] = ()
    mode: str = "inproc"
    intervals_s: dict[int, float | None] = field(
        default_factory=lambda: {i: 1.0 / hz for i, hz in STREAM_HZ.items()}
    )
    """Message id -> its streaming period [s of wall time]; None: not streamed."""
    next_param_list_s: float = 0.0
    """Wall time [s] before which a PARAM_REQUEST_LIST goes unanswered."""


def _ack(msg: mav.MAVLink_message, result: int) -> mav.MAVLink_message:
    return mav.MAVLink_command_ack_message(
        msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
    )


def _statustext(severity: int, text: str) -> list[mav.MAVLink_message]:
    return list(session_messages.statustext_messages(severity, text))


def command_answer(
    msg: mav.MAVLink_message, data: VehicleData, snap: Snapshot
) -> list[mav.MAVLink_message]:
    """COMMAND_ACK for a COMMAND_LONG / COMMAND_INT, then what it asked for."""
    command = msg.command
    if command in (mav.MAV_CMD_REQUEST_MESSAGE, mav.MAV_CMD_GET_HOME_POSITION):
        wanted = (
            int(msg.param1)
            if command == mav.MAV_CMD_REQUEST_MESSAGE
            else mav.MAVLINK_MSG_ID_HOME_POSITION
        )
        return _send_one(msg, wanted, snap)
    if command == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        return _send_one(msg, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, snap)
    if command == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
        return [_ack(msg, _set_interval(data, int(msg.param1), float(msg.param2)))]
    if command == mav.MAV_CMD_GET_MESSAGE_INTERVAL:
        wanted = int(msg.param1)
        if wanted not in BUILDERS:
            return [_ack(msg, mav.MAV_RESULT_UNSUPPORTED)]
        period = data.intervals_s.get(wanted)
        us = -1 if period is None else round(period * 1e6)
        return [
            _ack(msg, mav.MAV_RESULT_ACCEPTED),
            mav.MAVLink_message_interval_message(wanted, us),
        ]
    if command in REFUSED_COMMANDS:
        return [
            _ack(msg, mav.MAV_RESULT_DENIED),
            *_statustext(
                mav.MAV_SEVERITY_WARNING,
                "refused: the simulated vehicle is flown by its controller, not the ground station",
            ),
        ]
    return [_ack(msg, mav.MAV_RESULT_UNSUPPORTED)]


def _send_one(msg: mav.MAVLink_message, wanted: int, snap: Snapshot) -> list[mav.MAVLink_message]:
    builder = BUILDERS.get(wanted)
    if builder is None:
        return [_ack(msg, mav.MAV_RESULT_UNSUPPORTED)]
    reply = builder(snap)
    if reply is None:  # a state message before the first step
        return [_ack(msg, mav.MAV_RESULT_TEMPORARILY_REJECTED)]
    return [_ack(msg, mav.MAV_RESULT_ACCEPTED), reply]


def _set_interval(data: VehicleData, message_id: int, interval_us: float) -> int:
    """MAV_CMD_SET_MESSAGE_INTERVAL: -1 stops, 0 restores the default, > 0 sets [µs]."""
    if message_id not in BUILDERS or not interval_us == interval_us:  # unknown id or NaN
        return mav.MAV_RESULT_DENIED
    if interval_us == 0:
        default_hz = STREAM_HZ.get(message_id)
        data.intervals_s[message_id] = None if default_hz is None else 1.0 / default_hz
    elif interval_us < 0:
        data.intervals_s[message_id] = None
    else:
        data.intervals_s[message_id] = max(interval_us * 1e-6, MIN_INTERVAL_S)
    return mav.MAV_RESULT_ACCEPTED


def param_answer(
    msg: mav.MAVLink_message, data: VehicleData, now_s: float
) -> list[mav.MAVLink_message]:
    """PARAM_REQUEST_LIST: every PARAM_VALUE (at most once per PARAM_LIST_PERIOD_S of wall time
    now_s); READ: one (none for an unknown one); SET: the value unchanged, with a STATUSTEXT
    saying why."""
    parameters, kind = data.parameters, msg.get_type()
    if kind == "PARAM_REQUEST_LIST":
        if now_s < data.next_param_list_s:
            return []
        data.next_param_list_s = now_s + PARAM_LIST_PERIOD_S
        return [param_value_message(parameters, i) for i in range(len(parameters))]
    index = param_index(parameters, msg.param_id, getattr(msg, "param_index", -1))
    if index is None:
        if kind == "PARAM_SET":
            name = str(msg.param_id).rstrip("\x00")[:16]
            return _statustext(mav.MAV_SEVERITY_WARNING, f"PARAM_SET: no parameter {name!r}")
        return []
    reply = [param_value_message(parameters, index)]
    if kind == "PARAM_SET":
        name = parameters[index].name
        why = refusal(data.mode, parameters[index].source)
        reply += _statustext(mav.MAV_SEVERITY_WARNING, f"PARAM_SET {name} refused: {why}")
    return reply


def ftp_nak(msg: mav.MAVLink_message) -> list[mav.MAVLink_message]:
    """FILE_TRANSFER_PROTOCOL: NAK (unknown command) for any request: FTP is not served."""
    request = bytes(msg.payload)
    seq, session, opcode = struct.unpack_from("<HBB", request.ljust(4, b"\0"))
    header = struct.pack("<HBBBBBBI", (seq + 1) & 0xFFFF, session, FTP_NAK, 1, opcode, 0, 0, 0)
    payload = (header + bytes([FTP_ERROR_UNKNOWN_COMMAND])).ljust(FTP_PAYLOAD_BYTES, b"\0")
    return [
        mav.MAVLink_file_transfer_protocol_message(
            0, msg.get_srcSystem(), msg.get_srcComponent(), list(payload)
        )
    ]


def answer(
    msg: mav.MAVLink_message, data: VehicleData, snapshot: Callable[[], Snapshot], now_s: float
) -> list[mav.MAVLink_message]:
    """The replies to one message from the ground station at wall time now_s [s] (empty: it
    needs none, or a rate limit holds it back)."""
    kind = msg.get_type()
    if kind in ("COMMAND_LONG", "COMMAND_INT"):
        return command_answer(msg, data, snapshot())
    if kind in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
        return param_answer(msg, data, now_s)
    if kind in mission.MISSION_MESSAGES:
        return mission.mission_answer(msg, data.waypoints, data.home)
    if kind == "FILE_TRANSFER_PROTOCOL":
        return ftp_nak(msg)
    if kind == "TIMESYNC" and msg.tc1 == 0 and msg.ts1 > 0:
        return [mav.MAVLink_timesync_message(time.monotonic_ns(), msg.ts1)]
    return []
