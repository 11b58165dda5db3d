"""The flight session handshake, in common-dialect messages only (docs/mavlink.md §5).

    simulator -> controller  COMMAND_LONG MAV_CMD_USER_1  session start: id, mode, period, ...
    simulator -> controller  COMMAND_LONG MAV_CMD_USER_2  session end (end of flight)
    controller -> simulator  COMMAND_ACK                  result, result_param2 = the session id
    either way               STATUSTEXT                   why a start was refused, events

Every COMMAND_LONG parameter is a float32 on the wire, so each carries an integer below 2**24
(exact in float32): the 48-bit signing timestamp travels as two 24-bit halves. Pure functions;
readers raise LinkDecodeError when the content breaks the contract.
"""

from __future__ import annotations

import math
import secrets
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

from quadcosim.link.wire.codec import Identity, LinkDecodeError
from quadcosim.link.wire.signing import MAX_LINK_ID, packet_signature
from quadcosim.units import US_PER_MS

SESSION_START = mav.MAV_CMD_USER_1
SESSION_END = mav.MAV_CMD_USER_2
MODES = {1: "lockstep", 2: "realtime"}
"""COMMAND_LONG.param2 of a session start: how the simulator paces the flight."""
MODE_CODES = {name: code for code, name in MODES.items()}
PARAM_MAX = 2**24 - 1
"""The largest integer every float32 parameter carries exactly."""
_HALF_BITS = 24
_HALF_MASK = 2**_HALF_BITS - 1
STATUSTEXT_CHARS = 50
MAX_STATUSTEXT_CHUNKS = 4
"""A longer text is cut: at most this many 50-character chunks (MAVLink 2 chunking)."""


@dataclass(frozen=True, slots=True)
class SessionStart:
    """A session start (COMMAND_LONG MAV_CMD_USER_1, param1..7 in this order).

    session_id: 1..2**24-1, fresh per session; mode: lockstep | realtime; control_period_us:
    the flight's period [µs]; start_time_ms: simulation time of the session's first step [ms];
    link_id, start_timestamp: with signing, every packet of the session is signed with this
    link id and a timestamp >= start_timestamp (10 µs units since 2015), both ways; link_id 0:
    no signing. signature: (link id, timestamp) of the packet it came in (None: unsigned).
    """

    session_id: int
    mode: str
    control_period_us: int
    start_time_ms: int = 0
    link_id: int = 0
    start_timestamp: int = 0
    confirmation: int = 0
    signature: tuple[int, int] | None = None

    @property
    def control_period_s(self) -> float:
        return self.control_period_us / 1e6


@dataclass(frozen=True, slots=True)
class SessionEnd:
    """A session end (COMMAND_LONG MAV_CMD_USER_2, param1 = the session id)."""

    session_id: int
    confirmation: int = 0


@dataclass(frozen=True, slots=True)
class OtherCommand:
    """Any other COMMAND_LONG: answered with COMMAND_ACK MAV_RESULT_UNSUPPORTED."""

    command: int
    confirmation: int = 0


@dataclass(frozen=True, slots=True)
class CommandAck:
    """COMMAND_ACK: result is a MAV_RESULT; session_id echoes the session (result_param2)."""

    command: int
    result: int
    session_id: int

    @property
    def result_name(self) -> str:
        entry = mav.enums["MAV_RESULT"].get(self.result)
        return entry.name if entry is not None else f"MAV_RESULT {self.result}"


@dataclass(frozen=True, slots=True)
class StatusText:
    """STATUSTEXT: a MAV_SEVERITY and text; a long text comes in chunks of one chunk_id
    (chunk_seq 0, 1, ...; the last one shorter than 50 characters), see StatusTextJoiner."""

    severity: int
    text: str
    chunk_id: int = 0
    chunk_seq: int = 0

    @property
    def last_chunk(self) -> bool:
        return self.chunk_id == 0 or len(self.text) < STATUSTEXT_CHARS


class StatusTextJoiner:
    """Reassembles chunked STATUSTEXT (one text at a time, bounded)."""

    def __init__(self) -> None:
        self._id = 0
        self._parts: list[str] = []

    def add(self, part: StatusText) -> str | None:
        """The whole text once its last chunk is in, else None."""
        if part.chunk_id == 0:
            return part.text
        if part.chunk_id != self._id or part.chunk_seq == 0:
            self._id, self._parts = part.chunk_id, []
        self._parts.append(part.text)
        if not part.last_chunk and len(self._parts) < MAX_STATUSTEXT_CHUNKS:
            return None
        self._id = 0
        return "".join(self._parts)


def new_session_id() -> int:
    """A random session id in 1..2**24-1."""
    return 1 + secrets.randbelow(PARAM_MAX)


def new_link_id() -> int:
    """A random signing link id in 1..255 (0 is the link id of packets outside any session)."""
    return 1 + secrets.randbelow(MAX_LINK_ID)


def session_start_message(
    start: SessionStart, target: Identity
) -> mav.MAVLink_command_long_message:
    """COMMAND_LONG MAV_CMD_USER_1 for `start`, addressed to `target`."""
    for name in ("session_id", "control_period_us", "start_time_ms"):
        _check_param(name, getattr(start, name), low=1 if name != "start_time_ms" else 0)
    if start.mode not in MODE_CODES:
        raise ValueError(f"mode must be one of {tuple(MODE_CODES)}, got {start.mode!r}")
    if not 0 <= start.link_id <= MAX_LINK_ID:
        raise ValueError(f"link_id must be in [0, {MAX_LINK_ID}], got {start.link_id}")
    if not 0 <= start.start_timestamp < 2**48:
        raise ValueError(f"start_timestamp must be in [0, 2**48), got {start.start_timestamp}")
    return mav.MAVLink_command_long_message(
        target.system_id,
        target.component_id,
        SESSION_START,
        start.confirmation,
        float(start.session_id),
        float(MODE_CODES[start.mode]),
        float(start.control_period_us),
        float(start.start_time_ms),
        float(start.link_id),
        float(start.start_timestamp >> _HALF_BITS),
        float(start.start_timestamp & _HALF_MASK),
    )


def session_end_message(end: SessionEnd, target: Identity) -> mav.MAVLink_command_long_message:
    """COMMAND_LONG MAV_CMD_USER_2 ending session end.session_id."""
    _check_param("session_id", end.session_id, low=1)
    return mav.MAVLink_command_long_message(
        target.system_id,
        target.component_id,
        SESSION_END,
        end.confirmation,
        float(end.session_id),
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    )


def command_from_message(
    msg: mav.MAVLink_command_long_message,
) -> SessionStart | SessionEnd | OtherCommand:
    """The session command in a COMMAND_LONG; OtherCommand for any other command."""
    if msg.command == SESSION_END:
        return SessionEnd(_param_int(msg, "param1", low=1), msg.confirmation)
    if msg.command != SESSION_START:
        return OtherCommand(msg.command, msg.confirmation)
    mode_code = _param_int(msg, "param2", low=1)
    if mode_code not in MODES:
        raise LinkDecodeError(
            f"session start: param2 (mode) must be one of {dict(MODES)}, got {msg.param2}"
        )
    link_id = _param_int(msg, "param5")
    if link_id > MAX_LINK_ID:
        raise LinkDecodeError(f"session start: param5 (link id) must be <= 255, got {link_id}")
    high, low = _param_int(msg, "param6"), _param_int(msg, "param7")
    return SessionStart(
        session_id=_param_int(msg, "param1", low=1),
        mode=MODES[mode_code],
        control_period_us=_param_int(msg, "param3", low=1),
        start_time_ms=_param_int(msg, "param4"),
        link_id=link_id,
        start_timestamp=(high << _HALF_BITS) | low,
        confirmation=msg.confirmation,
        signature=packet_signature(msg.get_msgbuf()),
    )


def ack_message(
    command: int, result: int, session_id: int, target: Identity
) -> mav.MAVLink_command_ack_message:
    """COMMAND_ACK for `command` with MAV_RESULT `result`, echoing session_id."""
    return mav.MAVLink_command_ack_message(
        command, result, 0, int(session_id), target.system_id, target.component_id
    )


def ack_from_message(msg: mav.MAVLink_command_ack_message) -> CommandAck:
    """CommandAck from COMMAND_ACK."""
    return CommandAck(int(msg.command), int(msg.result), int(msg.result_param2))


def statustext_messages(severity: int, text: str) -> list[mav.MAVLink_statustext_message]:
    """STATUSTEXT for one line of text: one message, or numbered 50-character chunks."""
    data = text.encode("ascii", "replace")[: STATUSTEXT_CHARS * MAX_STATUSTEXT_CHUNKS - 1]
    if len(data) <= STATUSTEXT_CHARS:
        return [mav.MAVLink_statustext_message(severity, data, 0, 0)]
    chunks = [data[i : i + STATUSTEXT_CHARS] for i in range(0, len(data), STATUSTEXT_CHARS)]
    if len(chunks[-1]) == STATUSTEXT_CHARS:
        chunks.append(b"")  # the last chunk must be shorter than 50 characters
    text_id = 1 + secrets.randbelow(2**16 - 1)
    return [
        mav.MAVLink_statustext_message(severity, chunk, text_id, index)
        for index, chunk in enumerate(chunks)
    ]


def statustext_from_message(msg: mav.MAVLink_statustext_message) -> StatusText:
    """StatusText from STATUSTEXT."""
    text = msg.text.decode("ascii", "replace") if isinstance(msg.text, bytes) else str(msg.text)
    return StatusText(int(msg.severity), text.rstrip("\0"), int(msg.id), int(msg.chunk_seq))


def time_ms_of_us(time_us: int) -> int:
    """Simulation time [µs] -> whole ms as a session start carries it."""
    return round(time_us / US_PER_MS)


def _check_param(name: str, value: int, *, low: int = 0) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= PARAM_MAX:
        raise ValueError(f"{name} must be an int in [{low}, {PARAM_MAX}], got {value!r}")


def _param_int(msg: mav.MAVLink_command_long_message, name: str, *, low: int = 0) -> int:
    value = float(getattr(msg, name))
    if not (math.isfinite(value) and value == int(value) and low <= value <= PARAM_MAX):
        raise LinkDecodeError(
            f"session command: {name} must be a whole number in [{low}, {PARAM_MAX}], got {value}"
        )
    return int(value)
