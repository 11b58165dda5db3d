"""pymavlink's decode, made faster for the one case on the hot path: a valid, unsigned MAVLink 2
packet of a known message type.

pymavlink's MAVLink.decode rebuilds each message's field layout on every call (a loop with
slice sums, ~5 µs for ODOMETRY). fast_decode() computes the layout once per message type, with
the same algorithm, and builds the same message object (fields, header, raw buffer, CRC). It
returns None for everything else: signed, MAVLink 1, an unknown type, a bad length or a bad
CRC; the caller then runs pymavlink's own decode, which raises the proper error. The tests check
the result attribute by attribute against pymavlink's. MAVLinkParser is the pymavlink parser an
endpoint uses: this decode, and a fix to pymavlink's signature check.
"""

from __future__ import annotations

import struct
from functools import cache

from pymavlink.dialects.v20 import common as mav

_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_HEADER_BYTES = mav.HEADER_LEN_V2
_CRC_BYTES = 2
_PAYLOAD_SLICE_START = 6
"""pymavlink stores msgbuf[6:-2] as the payload (sic); kept identical."""

_SIGNATURE_LINK_ID_OFFSET = -13
"""Where a signed packet's link id sits, counted from its end."""

Layout = tuple[type, int, tuple[tuple[int, int, bool], ...] | None]


@cache
def _layout(msg_id: int) -> Layout | None:
    """(message class, unpacked size, per-field (index, length, scalar)) or None if unknown.

    The field entries follow pymavlink's decode: field i of the constructor comes from
    unpacked item sum(lengths[:orders[i]]), a list of `length` items unless it is a scalar or
    a char array (bytes). None entries mean "no arrays": field i is item orders[i].
    """
    msgtype = mav.mavlink_map.get(msg_id)
    if msgtype is None:
        return None
    order_map, len_map = msgtype.orders, msgtype.lengths
    if sum(len_map) == len(len_map):
        return msgtype, msgtype.unpacker.size, None
    sample = msgtype.unpacker.unpack(bytes(msgtype.unpacker.size))
    fields = []
    for order in order_map:
        length = len_map[order]
        tip = sum(len_map[:order])
        fields.append((tip, length, length == 1 or isinstance(sample[tip], bytes)))
    return msgtype, msgtype.unpacker.size, tuple(fields)


def fast_decode(msgbuf: bytearray) -> mav.MAVLink_message | None:
    """The message in msgbuf, as pymavlink's decode builds it, or None (see module doc)."""
    if (
        len(msgbuf) < _HEADER_BYTES + _CRC_BYTES
        or msgbuf[0] != mav.PROTOCOL_MARKER_V2
        or msgbuf[2] != 0
    ):
        return None
    _, mlen, incompat, compat, seq, system, component, id_low, id_high = _HEADER.unpack_from(msgbuf)
    if mlen != len(msgbuf) - _HEADER_BYTES - _CRC_BYTES:
        return None
    msg_id = id_low | (id_high << 16)
    layout = _layout(msg_id)
    if layout is None:
        return None
    msgtype, size, fields = layout
    crc = _CRC.unpack_from(msgbuf, len(msgbuf) - _CRC_BYTES)[0]
    crcbuf = msgbuf[1:-_CRC_BYTES]
    crcbuf.append(msgtype.crc_extra)
    if mav.x25crc(crcbuf).crc != crc:
        return None
    payload = bytes(msgbuf[_HEADER_BYTES:-_CRC_BYTES])
    if len(payload) < size:
        payload += bytes(size - len(payload))  # MAVLink 2 trims trailing zeros
    values = msgtype.unpacker.unpack(payload[:size])
    if fields is None:
        args = [values[order] for order in msgtype.orders]
    else:
        args = [
            values[tip] if scalar else list(values[tip : tip + length])
            for tip, length, scalar in fields
        ]
    args = [a.rstrip(b"\x00") if isinstance(a, bytes) else a for a in args]
    try:
        msg = msgtype(*args)
    except Exception:  # let pymavlink report it
        return None
    msg._signed = False
    msg._msgbuf = msgbuf
    msg._payload = msgbuf[_PAYLOAD_SLICE_START:-_CRC_BYTES]
    msg._crc = crc
    msg._header = mav.MAVLink_header(msg_id, incompat, compat, mlen, seq, system, component)
    return msg


class MAVLinkParser(mav.MAVLink):
    """pymavlink's MAVLink with one fix to signature checking (and fast_decode for valid
    unsigned packets).

    pymavlink stores a packet's signing timestamp for its stream before it compares the
    signature, so a single forged packet with a far-future timestamp would make every later
    genuine packet look like a replay. Here a failed check leaves the stream timestamp alone.
    """

    def decode(self, msgbuf: bytearray) -> mav.MAVLink_message:
        """pymavlink's decode, through mavlink_fast for valid unsigned packets when not signing."""
        if self.signing.secret_key is None:
            msg = fast_decode(msgbuf)
            if msg is not None:
                return msg
        return super().decode(msgbuf)

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        key = (msgbuf[_SIGNATURE_LINK_ID_OFFSET], srcSystem, srcComponent)
        streams = self.signing.stream_timestamps
        before = streams.get(key)
        accepted = super().check_signature(msgbuf, srcSystem, srcComponent)
        if not accepted:
            if before is None:
                streams.pop(key, None)
            else:
                streams[key] = before
        return accepted
