"""What a datagram from a stranger gets before anything decodes it: a header check, a budget.

A receiver pins its peer by address (docs/mavlink.md §2). A datagram from any other address may
still matter (a session start, a newcomer's HEARTBEAT), so it is not dropped unseen; but it gets
only what costs next to nothing. Its bytes must be whole MAVLink 2 packets (magic 0xFD, each
length adding up to the datagram's, no incompat flag but signing), at most MAX_PACKETS of them,
each from the expected system id with a message id the receiver takes from strangers. The
datagrams that pass are decoded only within a rate budget, per address and in all. Everything
else is dropped and counted, so a flood costs microseconds a datagram and cannot starve the
session. Pure checks; the caller passes `now`.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterable
from dataclasses import asdict, dataclass

from pymavlink.dialects.v20 import common as mav

from quadcosim.link.wire.udp import Address

MAX_PACKETS = 32
"""Packets a stranger's datagram may hold (a simulator without the handshake may batch its
first setpoint rows with its first ODOMETRY)."""
PER_ADDRESS_PER_S = 50.0
"""Datagrams decoded per second from one stranger (a simulator connecting sends ~15/s)."""
TOTAL_PER_S = 200.0
"""Datagrams decoded per second from all strangers together."""
MAX_TRACKED_ADDRESSES = 64
_MAGIC = mav.PROTOCOL_MARKER_V2
_HEADER_BYTES = mav.HEADER_LEN_V2
_CRC_BYTES = 2
_SIGNATURE_BYTES = mav.MAVLINK_SIGNATURE_BLOCK_LEN
_SYSTEM_OFFSET = 5
_MSGID_OFFSET = 7


@dataclass
class ScreenCounters:
    """Datagrams from addresses other than the peer, and what became of them (strangers =
    bad_header + over_budget + admitted)."""

    strangers: int = 0
    bad_header: int = 0
    """Not whole MAVLink 2 packets of the expected system and message ids: dropped unparsed."""
    over_budget: int = 0
    """A plausible header, but beyond the rate budget: dropped unparsed."""
    admitted: int = 0
    """Passed on to be decoded (and judged by the receiver's rules)."""

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


def packet_bounds(data: bytes, max_packets: int) -> list[tuple[int, int]] | None:
    """(start, end) of each packet when data is 1..max_packets complete MAVLink 2 packets with
    valid flags back to back and nothing else (a sender may batch messages in a datagram); else
    None. Headers only: no CRC, payload or signature is looked at."""
    bounds: list[tuple[int, int]] = []
    start, size = 0, len(data)
    while start < size:
        if len(bounds) == max_packets or size - start < _HEADER_BYTES + _CRC_BYTES:
            return None
        if data[start] != _MAGIC:
            return None
        flags = data[start + 2]
        if flags & ~mav.MAVLINK_IFLAG_SIGNED:
            return None
        end = start + _HEADER_BYTES + data[start + 1] + _CRC_BYTES
        end += _SIGNATURE_BYTES if flags else 0
        if end > size:
            return None
        bounds.append((start, end))
        start = end
    return bounds or None


def header_ok(data: bytes, system_id: int, message_ids: frozenset[int]) -> bool:
    """Whether data is 1..MAX_PACKETS whole MAVLink 2 packets (packet_bounds), each from
    system_id with a message id in message_ids."""
    bounds = packet_bounds(data, MAX_PACKETS)
    if bounds is None:
        return False
    return all(
        data[start + _SYSTEM_OFFSET] == system_id
        and int.from_bytes(data[start + _MSGID_OFFSET : start + _HEADER_BYTES], "little")
        in message_ids
        for start, _ in bounds
    )


class RateBudget:
    """A token bucket: `per_s` tokens a second, at most `per_s` held (one second's worth)."""

    def __init__(self, per_s: float, now_s: float) -> None:
        self.per_s = per_s
        self._tokens = per_s
        self._at_s = now_s

    def take(self, now_s: float) -> bool:
        """One token if there is one (refilled for the time since the last call)."""
        elapsed_s = max(now_s - self._at_s, 0.0)
        self._tokens = min(self.per_s, self._tokens + elapsed_s * self.per_s)
        self._at_s = now_s
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True


class StrangerScreen:
    """The screen of one receiver (see module doc).

    system_id: the peer's system id; message_ids: the MAVLink message names a stranger may
    send this receiver; per_address_per_s, total_per_s: the decode budget [datagrams/s].
    """

    def __init__(
        self,
        system_id: int,
        message_names: Iterable[str],
        *,
        per_address_per_s: float = PER_ADDRESS_PER_S,
        total_per_s: float = TOTAL_PER_S,
    ) -> None:
        self.system_id = system_id
        self.message_ids = frozenset(message_id(name) for name in message_names)
        self.per_address_per_s = per_address_per_s
        self.counters = ScreenCounters()
        self._total = RateBudget(total_per_s, 0.0)
        self._per_address: OrderedDict[Address, RateBudget] = OrderedDict()

    def admit(self, data: bytes, sender: Address, now_s: float) -> bool:
        """Whether a stranger's datagram may be decoded (counted either way); now_s: a
        monotonic clock [s]."""
        counters = self.counters
        counters.strangers += 1
        if not header_ok(data, self.system_id, self.message_ids):
            counters.bad_header += 1
            return False
        if not (self._budget_of(sender, now_s).take(now_s) and self._total.take(now_s)):
            counters.over_budget += 1
            return False
        counters.admitted += 1
        return True

    def _budget_of(self, sender: Address, now_s: float) -> RateBudget:
        budget = self._per_address.get(sender)
        if budget is None:
            budget = self._per_address[sender] = RateBudget(self.per_address_per_s, now_s)
            while len(self._per_address) > MAX_TRACKED_ADDRESSES:
                self._per_address.popitem(last=False)
        else:
            self._per_address.move_to_end(sender)
        return budget


def message_id(name: str) -> int:
    """The common-dialect message id of a message name (e.g. 'HEARTBEAT' -> 0)."""
    return getattr(mav, f"MAVLINK_MSG_ID_{name}")
