"""The QCS_TIME parts a controller on a modelled flight computer sends behind each answer
(link/wire/timing_message.py), kept by time_usec until all parts of an answer are in."""

from __future__ import annotations

from collections import OrderedDict
from typing import NamedTuple

import numpy as np

from quadcosim.link.wire.timing_message import ControllerTiming

MAX_TIMINGS_KEPT = 64


class PeriodTiming(NamedTuple):
    """A whole answer's timing: the period's changes (grid offset, rotor fractions (4,)) in
    order, the response time [ms] of the command in effect at its end (NaN: none yet), and
    the grid offset up to which they are known (ControllerTiming.sample_at)."""

    changes: tuple[tuple[int, np.ndarray], ...]
    response_ms: float
    sample_at: int


class PeerTimings:
    """The latest answers' QCS_TIME parts by time_usec (bounded)."""

    def __init__(self, max_kept: int = MAX_TIMINGS_KEPT) -> None:
        self.max_kept = max_kept
        self._parts: OrderedDict[int, dict[int, ControllerTiming]] = OrderedDict()
        self.held_steps: dict[int, int] = {}
        """Every answer's grid offset of the command in effect at its period's end, by
        time_usec: in real time the controller holds the answer that many grid steps after
        its state arrived (over the flight)."""

    def keep(self, item: ControllerTiming) -> None:
        """One part arrived (a second copy of a part replaces the first)."""
        parts = self._parts.setdefault(item.time_us, {})
        parts[item.part] = item
        if item.part == item.parts - 1:
            self.held_steps[item.time_us] = item.changes[-1][0]
        while len(self._parts) > self.max_kept:
            self._parts.popitem(last=False)

    def complete(self, time_us: int) -> PeriodTiming | None:
        """The answer to time_us's timing once every part is in, else None."""
        parts = self._parts.get(time_us)
        if not parts:
            return None
        first = next(iter(parts.values()))
        if len(parts) != first.parts or any(p.parts != first.parts for p in parts.values()):
            return None
        changes = tuple(c for index in range(first.parts) for c in parts[index].changes)
        return PeriodTiming(changes, first.response_ms, first.sample_at)
