"""The controller side's bounded buffer of streamed reference rows, and the preview built from it.

Rows (SET_POSITION_TARGET_LOCAL_NED, decoded to setpoints.Setpoint in world ENU) are keyed by the
time they are for, in whole milliseconds as time_boot_ms carries it. A row that comes again with
the same time replaces the stored one. The row spacing (the control period) is learned from the
stream itself: the smallest positive gap between successively received rows, so the controller
needs no scenario knowledge. Periods must therefore be whole milliseconds, which is all
time_boot_ms can express.

preview(time_us) answers the controller's question "what is my reference preview for the step
whose ODOMETRY.time_usec is time_us?": rows at t_k, t_k + Ts, ..., rows_needed of them. A
missing row repeats the nearest earlier row (lossy links); a missing row 0 falls back to the
newest row older than t_k. Without any row at or before t_k, or before the period is known, it
returns None and the controller does not answer that step. Asked for a complete preview (a
lockstep flight, whose every step must be the in-process step), a missing row is not filled: it
returns None, and the simulator's resend of the step sends the whole window again.
"""

from __future__ import annotations

import heapq
from dataclasses import asdict, dataclass

import numpy as np

from quadcosim.contract import ReferencePreview
from quadcosim.link.wire.setpoints import Setpoint
from quadcosim.units import MS_PER_S, US_PER_MS

ROW_WIDTH = 11
"""Values per row: position (3), velocity (3), acceleration (3), yaw, yaw rate."""
DEFAULT_CAPACITY_ROWS = 1024
"""Rows held at most; beyond it the oldest row is evicted (a flood cannot grow memory)."""


@dataclass
class SetpointCounters:
    """What happened to streamed rows and previews."""

    rows_stored: int = 0
    rows_replaced: int = 0
    """A row for a time already held (a resend) replaced the stored one."""
    rows_stale: int = 0
    """Rows for a time older than the current step, dropped on arrival."""
    rows_evicted: int = 0
    """Rows evicted because the buffer was full."""
    rows_filled: int = 0
    """Preview rows that were missing and repeated the nearest earlier row."""
    previews_unavailable: int = 0
    """Steps without any row at or before their time (the controller did not answer)."""
    previews_incomplete: int = 0
    """Steps whose complete preview (lockstep) lacked a row: not answered, not filled."""

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


class SetpointBuffer:
    """Reference rows keyed by time [ms]; builds ReferencePreview of rows_needed rows.

    Rows live in one preallocated table (capacity_rows + 1 rows of ROW_WIDTH values, the last
    one holding the row-0 fallback), so a preview is one fancy-indexing copy.
    """

    def __init__(self, rows_needed: int, capacity_rows: int = DEFAULT_CAPACITY_ROWS) -> None:
        if rows_needed < 1:
            raise ValueError(f"rows_needed must be >= 1, got {rows_needed}")
        if capacity_rows < rows_needed:
            raise ValueError(
                f"capacity_rows must be >= rows_needed = {rows_needed}, got {capacity_rows}"
            )
        self.rows_needed = rows_needed
        self.capacity_rows = capacity_rows
        self.counters = SetpointCounters()
        self._table = np.zeros((capacity_rows + 1, ROW_WIDTH))
        self._fallback_slot = capacity_rows
        self._has_fallback = False
        self._slots: dict[int, int] = {}
        self._free = list(range(capacity_rows - 1, -1, -1))
        self._times: list[int] = []
        """Heap of the stored row times, for pruning and eviction."""
        self._current_ms = -1
        self._last_inserted_ms: int | None = None
        self.period_ms: int | None = None
        """The learned row spacing [ms], None until two rows with different times arrived."""
        self._offsets_s = np.zeros(rows_needed)

    def __len__(self) -> int:
        return len(self._slots)

    def clear(self) -> None:
        """Forget every row, the learned period and the current step (a new flight); the
        counters go on counting."""
        self._has_fallback = False
        self._slots.clear()
        self._free = list(range(self.capacity_rows - 1, -1, -1))
        self._times.clear()
        self._current_ms = -1
        self._last_inserted_ms = None
        self.period_ms = None
        self._offsets_s = np.zeros(self.rows_needed)

    def insert(self, row: Setpoint) -> None:
        """Store one row (replacing a row for the same time); stale rows are dropped."""
        time_ms = round(row.time_s * MS_PER_S)
        if time_ms < self._current_ms:
            self.counters.rows_stale += 1
            return
        slot = self._slots.get(time_ms)
        if slot is not None:
            self.counters.rows_replaced += 1
        else:
            if not self._free:
                self._release(heapq.heappop(self._times))
                self.counters.rows_evicted += 1
            slot = self._slots[time_ms] = self._free.pop()
            heapq.heappush(self._times, time_ms)
            self.counters.rows_stored += 1
        values = self._table[slot]
        values[0:3] = row.position_m
        values[3:6] = row.velocity_m_s
        values[6:9] = row.acceleration_m_s2
        values[9] = row.yaw_rad
        values[10] = row.yaw_rate_rad_s
        self._learn_period(time_ms)

    def preview(self, time_us: int, complete: bool = False) -> ReferencePreview | None:
        """The preview for the step at time_us [µs], or None when it cannot be built yet (with
        complete: also when any of its rows is missing)."""
        now_ms = round(time_us / US_PER_MS)
        self._prune(now_ms)
        slots = self._slots
        first = slots.get(now_ms)
        if complete and (first is None or self.rows_needed > 1 and self.period_ms is None):
            self.counters.previews_incomplete += 1
            return None
        if first is None and self._has_fallback:
            first = self._fallback_slot
            self.counters.rows_filled += 1
        period = self.period_ms
        if first is None or (self.rows_needed > 1 and period is None):
            self.counters.previews_unavailable += 1
            return None
        chosen = [first]
        if self.rows_needed > 1:
            chosen += [
                slots.get(t)
                for t in range(now_ms + period, now_ms + self.rows_needed * period, period)
            ]
        if None in chosen and complete:
            self.counters.previews_incomplete += 1
            return None
        if None in chosen:  # a lossy link: repeat the nearest earlier row
            for i in range(1, len(chosen)):
                if chosen[i] is None:
                    chosen[i] = chosen[i - 1]
                    self.counters.rows_filled += 1
        table = self._table[chosen]
        return ReferencePreview(
            now_ms / MS_PER_S + self._offsets_s,
            table[:, 0:3],
            table[:, 3:6],
            table[:, 6:9],
            table[:, 9],
            table[:, 10],
        )

    def _release(self, time_ms: int) -> None:
        self._free.append(self._slots.pop(time_ms))

    def _prune(self, now_ms: int) -> None:
        """Drop rows older than now_ms, keeping the newest of them as the row-0 fallback."""
        if now_ms <= self._current_ms:
            return
        self._current_ms = now_ms
        times = self._times
        while times and times[0] < now_ms:  # the heap pops oldest first: the last is newest
            oldest = heapq.heappop(times)
            self._table[self._fallback_slot] = self._table[self._slots[oldest]]
            self._has_fallback = True
            self._release(oldest)

    def _learn_period(self, time_ms: int) -> None:
        last = self._last_inserted_ms
        self._last_inserted_ms = time_ms
        if last is None or time_ms == last:
            return
        gap = abs(time_ms - last)
        if self.period_ms is None or gap < self.period_ms:
            self.period_ms = gap
            self._offsets_s = np.arange(self.rows_needed) * (gap / MS_PER_S)
