"""One side of the MAVLink 2 link: packs outgoing messages, screens incoming datagrams.

Incoming bytes are untrusted. parse() never raises on them: every packet that is malformed,
truncated, has a bad CRC, is MAVLink 1, comes from a foreign system, is addressed to another
system, is of a type outside the contract, or (with signing on) is unsigned or wrongly signed,
is counted in LinkCounters and dropped. decode() additionally turns the survivors into the
codec's dataclasses, counting (not raising on) content that breaks the contract. Each drop also
notes its reason and first offending values in `rejections` (rejections.py), which error
messages quote. With signing and a session (session_link), signed packets of another session
(another link id, or a timestamp older than the session's start) are dropped too.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterable
from typing import Protocol

from pymavlink.dialects.v20 import common as mav

from quadcosim.link.wire import (
    codec,
    gain_messages,
    housekeeping,
    session_messages,
    setpoints,
    step_codec,
    step_items,
    timing_message,
)
from quadcosim.link.wire.codec import Identity, LinkDecodeError
from quadcosim.link.wire.link_counters import LinkCounters
from quadcosim.link.wire.mavlink_fast import MAVLinkParser
from quadcosim.link.wire.rejections import Rejections
from quadcosim.link.wire.screen import packet_bounds
from quadcosim.link.wire.signing import SigningConfig, packet_signature, signing_timestamp_now
from quadcosim.link.wire.step_packets import (
    Outgoing,
    WireMessage,
    frame,
    read_packet,
)

MAX_DATAGRAM_BYTES = 4096
"""Longer datagrams are dropped unparsed (one MAVLink 2 packet is at most 280 bytes)."""
MAX_PACKETS_PER_DATAGRAM = MAX_DATAGRAM_BYTES // (mav.HEADER_LEN_V2 + 2)
"""Every packet a datagram can hold (the smallest MAVLink 2 packet is 12 bytes)."""

LinkItem = (
    codec.Odometry
    | setpoints.Setpoint
    | codec.ActuatorControls
    | codec.ControllerInternals
    | timing_message.ControllerTiming
    | housekeeping.Heartbeat
    | housekeeping.Timesync
    | session_messages.SessionStart
    | session_messages.SessionEnd
    | session_messages.OtherCommand
    | session_messages.CommandAck
    | session_messages.StatusText
)

_DECODERS: dict[str, Callable[[mav.MAVLink_message], LinkItem]] = {
    "ODOMETRY": codec.odometry_from_message,
    "SET_POSITION_TARGET_LOCAL_NED": setpoints.setpoint_from_message,
    "HIL_ACTUATOR_CONTROLS": codec.actuator_from_message,
    "DEBUG_FLOAT_ARRAY": timing_message.debug_array_from_message,
    "HEARTBEAT": housekeeping.heartbeat_from_message,
    "TIMESYNC": housekeeping.timesync_from_message,
    "COMMAND_LONG": session_messages.command_from_message,
    "COMMAND_ACK": session_messages.ack_from_message,
    "STATUSTEXT": session_messages.statustext_from_message,
    "PARAM_SET": gain_messages.gain_from_message,
    "PARAM_VALUE": gain_messages.gain_from_message,
}
CONTRACT_MESSAGE_TYPES = frozenset(_DECODERS)
SESSION_EXEMPT_TYPES = frozenset(("COMMAND_LONG", "HEARTBEAT"))
"""Signed packets of these types pass the session filter: a newer session's start (checked by
the session logic itself) and a newcomer's HEARTBEAT (which only ever gets a HEARTBEAT back)."""


def decode_message(msg: mav.MAVLink_message) -> LinkItem:
    """The codec dataclass for a contract message; LinkDecodeError for anything else."""
    return _decode_named(msg.get_type(), msg)


def _decode_named(name: str, msg) -> LinkItem:
    """decode_message for msg (a pymavlink message, or a step_packets view) of type name."""
    decoder = _DECODERS.get(name)
    if decoder is None:
        raise LinkDecodeError(f"{name} is not a quadcosim link message")
    return decoder(msg)


class PacketRecorder(Protocol):
    """Receives the raw bytes of every packet sent and every packet accepted (e.g. TlogWriter)."""

    def record(self, packet: bytes) -> None: ...


class MavlinkEndpoint:
    """MAVLink 2 packing and defensive parsing for one identity; no sockets, no threads.

    peer_system_id: packets from any other system are dropped (None: accept every system).
    signing: sign outgoing and require valid signatures on incoming packets.
    accept_types: message types passed on; others are counted as unexpected_type.
    recorder: gets every packet sent and every packet accepted.
    compiled: the step messages read by the compiled codec (step_codec) when it is loaded;
    False: by Python (the reference).
    """

    def __init__(
        self,
        identity: Identity,
        peer_system_id: int | None = None,
        *,
        signing: SigningConfig | None = None,
        accept_types: Iterable[str] = CONTRACT_MESSAGE_TYPES,
        recorder: PacketRecorder | None = None,
        rejections: Rejections | None = None,
        compiled: bool = True,
    ) -> None:
        self.identity = identity
        self.compiled = compiled
        self.peer_system_id = peer_system_id
        self.accept_types = frozenset(accept_types)
        self.recorder = recorder
        self.counters = LinkCounters()
        self.rejections = rejections if rejections is not None else Rejections()
        self.session_link: tuple[int, int] | None = None
        """With signing: (link id, first timestamp) of the current session, or None."""
        self._mav = MAVLinkParser(None, identity.system_id, identity.component_id)
        self._mav.robust_parsing = True
        self.signing_enabled = signing is not None
        if signing is not None:
            state = self._mav.signing
            state.secret_key = signing.secret_key
            state.link_id = signing.link_id
            state.sign_outgoing = True
            state.allow_unsigned_callback = None
            state.timestamp = (
                signing_timestamp_now()
                if signing.initial_timestamp is None
                else signing.initial_timestamp
            )

    def use_session_link(
        self, link_id: int, start_timestamp: int, *, accept_only: bool = True
    ) -> None:
        """With signing: sign with link_id from now on, never with a timestamp older than
        start_timestamp, and (accept_only) accept signed packets (SESSION_EXEMPT_TYPES aside)
        only with that link id and a timestamp >= start_timestamp. Without signing: nothing."""
        if not self.signing_enabled:
            return
        state = self._mav.signing
        state.link_id = link_id
        state.timestamp = max(state.timestamp, start_timestamp)
        if accept_only:
            self.session_link = (link_id, start_timestamp)

    @property
    def signing_timestamp(self) -> int:
        """The next outgoing signing timestamp (10 µs units since 2015); 0 without signing."""
        return self._mav.signing.timestamp if self.signing_enabled else 0

    def encode(self, msg: Outgoing) -> bytes:
        """The MAVLink 2 packet for msg from this identity (signed if signing is on); a step
        message already packed (step_packets.WireMessage) is framed without pymavlink."""
        link = self._mav
        if isinstance(msg, WireMessage):
            signing = link.signing if self.signing_enabled else None
            packet = frame(msg, link.seq, link.srcSystem, link.srcComponent, signing)
        else:
            packet = msg.pack(link)
        link.seq = (link.seq + 1) % 256
        self.counters.packets_sent += 1
        if self.recorder is not None:
            self.recorder.record(packet)
        return packet

    def parse(self, datagram: bytes) -> list[mav.MAVLink_message]:
        """The acceptable messages in one datagram, in order; everything else counted, dropped."""
        if len(datagram) > MAX_DATAGRAM_BYTES:
            self.counters.oversized += 1
            self.rejections.note(
                "oversized", None, f"datagram of {len(datagram)} bytes > {MAX_DATAGRAM_BYTES}"
            )
            return []
        if not datagram:
            self.counters.malformed += 1
            self.rejections.note("malformed", None, "an empty datagram")
            return []
        accepted: list[mav.MAVLink_message] = []
        bounds = packet_bounds(datagram, MAX_PACKETS_PER_DATAGRAM)
        if bounds is not None:
            for start, end in bounds:
                self._screen(self._decode_packet(datagram[start:end]), accepted)
            return accepted
        data = bytes(datagram)
        counted_truncation = False
        while data:
            for msg in self._feed(data):
                self._screen(msg, accepted)
            if self._mav.buf_len() == 0:
                break
            if not counted_truncation:
                self.counters.truncated += 1
                self.rejections.note("truncated", None, "datagram ends inside a packet")
                counted_truncation = True
            # resynchronise one byte after the marker that opened the unfinished packet
            data = bytes(self._mav.buf[self._mav.buf_index + 1 :])
            self._reset_parser()
        return accepted

    def decode(self, datagram: bytes) -> list[LinkItem]:
        """parse() then decode_message() for each message; bad content counted, not raised.
        Without signing, a step message that passes every check of _screen is read straight
        into its dataclass (step_packets); any other packet takes parse()'s path."""
        items: list[LinkItem] = []
        bounds = None
        if not self.signing_enabled and len(datagram) <= MAX_DATAGRAM_BYTES:
            bounds = packet_bounds(datagram, MAX_PACKETS_PER_DATAGRAM)
        if bounds is None:
            for msg in self.parse(datagram):
                self._decode_into(msg.get_type(), msg, items)
            return items
        for start, end in bounds:
            packet = datagram if end - start == len(datagram) else datagram[start:end]
            compiled = step_codec.read(packet) if self.compiled else None
            if compiled is not None:
                name, build = step_items.READERS[compiled[0]]
                if self._plainly_accepted(name, compiled[1], compiled[2]):
                    self._accept_plain(packet)
                    items.append(build(compiled[3], compiled[4:]))
                    continue
            read = read_packet(datagram, start, end)
            if read is not None and self._plainly_accepted(
                read[0].name, read[1], read[2].target_system if read[0].targeted else 0
            ):
                self._accept_plain(packet)
                self._decode_into(read[0].name, read[2], items)
                continue
            accepted: list[mav.MAVLink_message] = []
            self._screen(self._decode_packet(datagram[start:end]), accepted)
            for msg in accepted:
                self._decode_into(msg.get_type(), msg, items)
        return items

    def _plainly_accepted(self, name: str, system_id: int, target_system: int) -> bool:
        """Whether an unsigned step message passes _screen (peer, type, target, session);
        target_system 0 for a type without one."""
        return (
            (self.peer_system_id is None or system_id == self.peer_system_id)
            and name in self.accept_types
            and target_system in (0, self.identity.system_id)
            and self.session_link is None
        )

    def _accept_plain(self, packet: bytes) -> None:
        self.counters.packets_accepted += 1
        if self.recorder is not None:
            self.recorder.record(bytes(packet))

    def _decode_into(self, name: str, msg, items: list[LinkItem]) -> None:
        try:
            items.append(_decode_named(name, msg))
        except LinkDecodeError as error:
            self.counters.invalid_content += 1
            self.rejections.note("invalid_content", name, str(error))

    def _decode_packet(self, packet: bytes) -> mav.MAVLink_message:
        """The fast path for a complete MAVLink 2 packet (a datagram holds whole packets):
        pymavlink's decode (CRC, signature, payload) without its byte-stream state machine;
        a failure becomes BAD_DATA exactly as robust parsing would report it."""
        buffer = bytearray(packet)
        try:
            return self._mav.decode(buffer)
        except mav.MAVError as error:
            return mav.MAVLink_bad_data(buffer, error.message)
        except (struct.error, ValueError, IndexError, TypeError) as error:
            return mav.MAVLink_bad_data(buffer, f"malformed: {error}")

    def _feed(self, data: bytes) -> list[mav.MAVLink_message]:
        try:
            return self._mav.parse_buffer(data) or []
        except (mav.MAVError, struct.error, ValueError, IndexError, TypeError):
            # robust_parsing turns decode errors into BAD_DATA; this guards the rest
            self.counters.malformed += 1
            self.rejections.note("malformed", None, "malformed bytes")
            self._reset_parser()
            return []

    def _reset_parser(self) -> None:
        self._mav.buf = bytearray()
        self._mav.buf_index = 0
        self._mav.expected_length = mav.HEADER_LEN_V1 + 2

    def _screen(self, msg: mav.MAVLink_message, accepted: list[mav.MAVLink_message]) -> None:
        counters = self.counters
        msg_id = msg.get_msgId()
        if msg_id == mav.MAVLINK_MSG_ID_BAD_DATA:
            self._count_bad_data(msg)
        elif msg_id == mav.MAVLINK_MSG_ID_UNKNOWN:
            counters.unknown_message += 1
            self.rejections.note("unknown_message", None, f"{msg.get_type()}: not in common.xml")
        elif msg.get_msgbuf()[0] != mav.PROTOCOL_MARKER_V2:
            counters.mavlink1 += 1
            self.rejections.note(
                "mavlink1",
                msg.get_type(),
                "MAVLink 1 framing (magic 0xFE); this link speaks MAVLink 2 only",
            )
        elif self.peer_system_id is not None and msg.get_srcSystem() != self.peer_system_id:
            counters.foreign_system += 1
            self.rejections.note(
                "foreign_system",
                None,
                f"system id {msg.get_srcSystem()}, expected {self.peer_system_id}",
            )
        elif msg.get_type() not in self.accept_types:
            counters.unexpected_type += 1
            self.rejections.note(
                "unexpected_type", None, f"{msg.get_type()} is not a message of this link"
            )
        elif getattr(msg, "target_system", 0) not in (0, self.identity.system_id):
            counters.wrong_target += 1
            self.rejections.note(
                "wrong_target",
                msg.get_type(),
                f"target_system {msg.target_system}, expected 0 or {self.identity.system_id}",
            )
        elif self.session_link is not None and not self._in_session(msg):
            counters.other_session += 1
        else:
            counters.packets_accepted += 1
            if self.recorder is not None:
                self.recorder.record(bytes(msg.get_msgbuf()))
            accepted.append(msg)

    def _in_session(self, msg: mav.MAVLink_message) -> bool:
        """A signed packet of the current session, or of a type the session filter exempts."""
        if msg.get_type() in SESSION_EXEMPT_TYPES:
            return True
        signature = packet_signature(msg.get_msgbuf())
        link_id, start = self.session_link
        if signature is not None and signature[0] == link_id and signature[1] >= start:
            return True
        got = (
            "unsigned" if signature is None else f"link id {signature[0]}, timestamp {signature[1]}"
        )
        self.rejections.note(
            "other_session",
            msg.get_type(),
            f"signed for another session ({got}; this session: link id {link_id}, "
            f"timestamp >= {start}): a replay?",
        )
        return False

    def _count_bad_data(self, msg: mav.MAVLink_bad_data) -> None:
        reason = str(msg.reason)
        data = bytes(msg.data)
        if reason.startswith("Invalid signature"):
            signed = (
                len(data) > 2
                and data[0] == mav.PROTOCOL_MARKER_V2
                and data[2] & mav.MAVLINK_IFLAG_SIGNED
            )
            if signed:
                self.counters.bad_signature += 1
                self.rejections.note(
                    "bad_signature", None, "bad signature or replayed timestamp (keys differ?)"
                )
            else:
                self.counters.unsigned_rejected += 1
                self.rejections.note(
                    "unsigned_rejected",
                    None,
                    "unsigned, but signing is on here (give both sides --signing-key)",
                )
        elif "CRC" in reason:
            self.counters.bad_crc += 1
            self.rejections.note("bad_crc", None, "bad CRC (corrupted, or another dialect)")
        else:
            self.counters.malformed += 1
            self.rejections.note("malformed", None, f"malformed: {reason}")
