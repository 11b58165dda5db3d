"""The simulator side of the setpoint stream: each reference row sent once, in time order, ahead.

Streaming rule (docs/mavlink.md §4): by the time ODOMETRY k goes out, the rows for t_k ...
t_{k+lead-1} have been sent. The transport calls send_new(preview, lead - 1) before ODOMETRY k
(at step 0 this is the whole initial window) and send_new(preview, lead) right after it, while
the controller computes, so the row step k + 1 needs is already on its way. resend() sends a
window again (a restarted controller, a lockstep resend, a real-time resync). Built messages
are cached per row time, so a resend costs only the packing.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable

from quadcosim.contract import ReferencePreview
from quadcosim.link.wire import codec, setpoints
from quadcosim.link.wire.step_packets import Outgoing, WireMessage
from quadcosim.units import MS_PER_S

Sender = Callable[[Outgoing], int]


def row_time_ms(preview: ReferencePreview, index: int) -> int:
    """The time_boot_ms of preview row `index`."""
    return round(float(preview.time_s[index]) * MS_PER_S)


class SetpointStream:
    """Sends SET_POSITION_TARGET_LOCAL_NED rows of successive previews through `send`."""

    def __init__(self, send: Sender) -> None:
        self._send = send
        self._last_sent_ms = -1
        self._cache: OrderedDict[int, WireMessage] = OrderedDict()
        self.rows_sent = 0

    def send_new(self, preview: ReferencePreview, last_index: int) -> None:
        """Send the rows 0..last_index of preview that are newer than any row sent so far."""
        if row_time_ms(preview, last_index) <= self._last_sent_ms:
            return  # the usual case: nothing new (rows are in time order)
        self._prune(row_time_ms(preview, 0))
        first = last_index
        while first > 0 and row_time_ms(preview, first - 1) > self._last_sent_ms:
            first -= 1
        for index in range(first, last_index + 1):
            self._send_row(preview, index, row_time_ms(preview, index))

    def resend(self, preview: ReferencePreview, last_index: int) -> None:
        """Send rows 0..last_index of preview again, whether sent before or not."""
        self._prune(row_time_ms(preview, 0))
        for index in range(last_index + 1):
            self._send_row(preview, index, row_time_ms(preview, index))

    def _send_row(self, preview: ReferencePreview, index: int, time_ms: int) -> None:
        msg = self._cache.get(time_ms)
        if msg is None:
            row = setpoints.setpoint_of_row(preview, index)
            msg = self._cache[time_ms] = setpoints.setpoint_wire(row, codec.CONTROLLER)
        self._send(msg)
        self.rows_sent += 1
        self._last_sent_ms = max(self._last_sent_ms, time_ms)

    def _prune(self, oldest_ms: int) -> None:
        cache = self._cache  # keys in insertion order, which is time order
        while cache and next(iter(cache)) < oldest_ms:
            cache.popitem(last=False)
