"""The four messages of every step, packed and read without pymavlink's message objects.

ODOMETRY and SET_POSITION_TARGET_LOCAL_NED (simulator -> controller), HIL_ACTUATOR_CONTROLS and
DEBUG_FLOAT_ARRAY (controller -> simulator) cross the link every step. pymavlink builds an
object per message and frames it field by field (~2 µs to build an ODOMETRY, ~3 µs to pack it,
~5 µs to read one back). Here a builder hands over the field values and each message is packed
with its pymavlink class's own precompiled struct (`unpacker`), framed as MAVLink 2 (trailing
zero bytes of the payload cut, CRC-16/MCRF4XX with the message's CRC_EXTRA, signed when the
endpoint signs), and read back into a named tuple with pymavlink's field names, so the codec's
readers take either. read_packet() takes only an unsigned, well-formed packet of one of the four
with a good CRC; everything else goes to pymavlink's decode (endpoint.py), which counts the
reason. The tests hold the bytes to pymavlink's in both directions.
"""

from __future__ import annotations

import hashlib
import operator
import struct
from collections import namedtuple
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

STEP_MESSAGE_CLASSES = (
    mav.MAVLink_odometry_message,
    mav.MAVLink_set_position_target_local_ned_message,
    mav.MAVLink_hil_actuator_controls_message,
    mav.MAVLink_debug_float_array_message,
)
_HEADER = struct.Struct("<BBBBBBBHB")
_HEADER_BYTES = mav.HEADER_LEN_V2
_CRC_BYTES = 2
_MAGIC = mav.PROTOCOL_MARKER_V2
_IFLAG_SIGNED = mav.MAVLINK_IFLAG_SIGNED
_SIGNATURE_HEAD = struct.Struct("<BQ")
_SIGNATURE_HEAD_BYTES = 7
"""link id (1 byte) and the 6 low bytes of the timestamp."""
_SIGNATURE_BYTES = 6


_MCRF4XX = getattr(mav, "mcrf4xx", None)
"""pymavlink's compiled CRC (from fastcrc) when installed; else its Python x25crc."""
_CRC_START = 0xFFFF


def _crc(data: bytes, crc_extra: int) -> int:
    """CRC-16/MCRF4XX of data, then of the CRC_EXTRA byte (MAVLink's x25crc)."""
    if _MCRF4XX is not None:
        return _MCRF4XX(bytes((crc_extra,)), _MCRF4XX(data, _CRC_START))
    return mav.x25crc(data + bytes((crc_extra,))).crc


@dataclass(frozen=True)
class StepLayout:
    """How one message type is packed and read: its class, its wire order and its view.

    wire_fields: per wire field (in struct order), the index of the constructor argument it
    comes from and whether that argument is an array (flattened into the struct).
    """

    msg_class: type
    name: str
    msg_id: int
    crc_extra: int
    struct: struct.Struct
    wire_fields: tuple[tuple[int, bool], ...]
    pack: Callable[[Sequence], bytes]
    """The payload of the constructor arguments (the struct's pack over wire_fields)."""
    view: type
    pick: Callable[[tuple], tuple]
    """The constructor's arguments (arrays as tuples) out of the struct's flat values."""
    char_fields: tuple[int, ...]
    """Constructor arguments that are char arrays (read as pymavlink reads them: the text up
    to the first zero byte, ASCII)."""
    targeted: bool
    """The message has a target_system field."""


def _packer(pack: Callable[..., bytes], wire_fields: tuple[tuple[int, bool], ...]) -> Callable:
    """pack(...) of the wire fields of constructor arguments `a`, as one expression spelling
    every field out (the way pymavlink's generated pack() does), made once per message type
    from the class's own field tables."""
    fields = ", ".join(f"*a[{i}]" if array else f"a[{i}]" for i, array in wire_fields)
    return eval(f"lambda a: pack({fields})", {"pack": pack})  # trusted: built from ints above


def _layout(msg_class: type) -> StepLayout:
    names = msg_class.fieldnames
    sample = msg_class.unpacker.unpack(bytes(msg_class.unpacker.size))
    wire, picks, chars = [], [None] * len(names), []
    flat = 0
    for wire_index, name in enumerate(msg_class.ordered_fieldnames):
        length = msg_class.lengths[wire_index]
        ctor = names.index(name)
        is_char = isinstance(sample[flat], bytes)
        array = msg_class.array_lengths[wire_index] > 0 and not is_char
        wire.append((ctor, array))
        picks[ctor] = slice(flat, flat + length) if array else flat
        if is_char:
            chars.append(ctor)
        flat += 1 if is_char else length
    return StepLayout(
        msg_class=msg_class,
        name=msg_class.msgname,
        msg_id=msg_class.id,
        crc_extra=msg_class.crc_extra,
        struct=msg_class.unpacker,
        wire_fields=tuple(wire),
        pack=_packer(msg_class.unpacker.pack, tuple(wire)),
        view=namedtuple(msg_class.msgname.title().replace("_", "") + "View", names),
        pick=operator.itemgetter(*picks),
        char_fields=tuple(chars),
        targeted="target_system" in names,
    )


LAYOUTS = {cls.id: _layout(cls) for cls in STEP_MESSAGE_CLASSES}
"""The four step messages by message id."""
_BY_CLASS = {layout.msg_class: layout for layout in LAYOUTS.values()}


@dataclass(frozen=True, slots=True)
class WireMessage:
    """One of the four step messages as its packed payload (what MavlinkEndpoint.encode frames).

    layout: the message type; payload: its fields in wire order, struct-packed (full length)."""

    layout: StepLayout
    payload: bytes

    def get_type(self) -> str:
        """The MAVLink message name, as pymavlink's get_type()."""
        return self.layout.name


Outgoing = mav.MAVLink_message | WireMessage
"""What MavlinkEndpoint.encode packs: a pymavlink message, or a step message already packed."""


def wire_message(msg_class: type, args: Sequence) -> WireMessage:
    """msg_class's message with the constructor arguments args (pymavlink's order and types:
    arrays as sequences, char arrays as bytes), packed; struct.error when a value does not fit."""
    layout = _BY_CLASS[msg_class]
    return WireMessage(layout, layout.pack(args))


def frame(
    message: WireMessage,
    seq: int,
    system_id: int,
    component_id: int,
    signing: mav.MAVLinkSigning | None = None,
) -> bytes:
    """The MAVLink 2 packet of message: header, payload without its trailing zero bytes (one
    kept), CRC; signed with signing's key, link id and timestamp (then advanced) when given."""
    layout = message.layout
    payload = message.payload.rstrip(b"\0") or message.payload[:1]
    flags = 0 if signing is None else _IFLAG_SIGNED
    msg_id = layout.msg_id
    head = _HEADER.pack(
        _MAGIC, len(payload), flags, 0, seq, system_id, component_id, msg_id & 0xFFFF, msg_id >> 16
    )
    body = head + payload
    packet = body + _crc(body[1:], layout.crc_extra).to_bytes(_CRC_BYTES, "little")
    if signing is None:
        return packet
    packet += _SIGNATURE_HEAD.pack(signing.link_id, signing.timestamp)[:_SIGNATURE_HEAD_BYTES]
    digest = hashlib.sha256(signing.secret_key + packet).digest()
    signing.timestamp += 1
    return packet + digest[:_SIGNATURE_BYTES]


def read_packet(data: bytes, start: int, end: int) -> tuple[StepLayout, int, tuple] | None:
    """(layout, source system id, view) of the unsigned step message in data[start:end], or None
    when that is anything else: signed, another type, a bad length or a bad CRC."""
    if end - start < _HEADER_BYTES + _CRC_BYTES:
        return None
    magic, length, flags, _, _, system_id, _, id_low, id_high = _HEADER.unpack_from(data, start)
    layout = LAYOUTS.get(id_low | (id_high << 16))
    if (
        layout is None
        or magic != _MAGIC
        or flags
        or length != end - start - _HEADER_BYTES - _CRC_BYTES
        or length > layout.struct.size
    ):
        return None
    crc = data[end - 2] | (data[end - 1] << 8)
    if _crc(data[start + 1 : end - _CRC_BYTES], layout.crc_extra) != crc:
        return None
    payload = data[start + _HEADER_BYTES : end - _CRC_BYTES]
    if length < layout.struct.size:
        payload += bytes(layout.struct.size - length)  # MAVLink 2 cut its trailing zeros
    values = layout.pick(layout.struct.unpack(payload))
    if layout.char_fields:
        values = list(values)
        for index in layout.char_fields:
            values[index] = values[index].split(b"\0", 1)[0].decode("ascii", errors="replace")
    return layout, system_id, layout.view._make(values)
