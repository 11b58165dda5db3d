"""Why packets were rejected, with the first offending values: what an error message quotes.

Every drop counter of the link (LinkCounters, the simulator's answer book) also notes its
reason here with a one-line detail ("system id 2, expected 1", "controls[0] = 3.4 outside
[0, 1]"). Two tallies are kept: since the last clear_window() (the simulator clears it at each
accepted answer, so it holds what went wrong while it waited) and over the whole flight.
describe() names the dominant reason of the window, or of the flight when the window is empty.
"""

from __future__ import annotations

from dataclasses import dataclass

MAX_REASONS = 32
"""Distinct reasons kept per tally (there are fewer; a bound all the same)."""


@dataclass
class Rejection:
    """One reason: how many packets, of which message type (None: unknown), the first detail."""

    count: int
    message_type: str | None
    detail: str

    def describe(self) -> str:
        if self.message_type is None:
            noun = "packet was" if self.count == 1 else "packets were"
            return f"{self.count} {noun} rejected: {self.detail}"
        verb = "was" if self.count == 1 else "were"
        return f"{self.count} {self.message_type} arrived and {verb} rejected: {self.detail}"


class Rejections:
    """Tallies of rejection reasons (see module doc); note() is cheap after the first."""

    def __init__(self) -> None:
        self.window: dict[str, Rejection] = {}
        self.total: dict[str, Rejection] = {}

    def note(self, reason: str, message_type: str | None, detail: str) -> None:
        """One packet rejected for `reason`; detail is kept only for the first of a tally."""
        for tally in (self.window, self.total):
            entry = tally.get(reason)
            if entry is not None:
                entry.count += 1
            elif len(tally) < MAX_REASONS:
                tally[reason] = Rejection(1, message_type, detail)

    def clear_window(self) -> None:
        if self.window:
            self.window.clear()

    def dominant(self) -> Rejection | None:
        """The most frequent reason of the window (else of the flight); None if nothing."""
        tally = self.window or self.total
        if not tally:
            return None
        return max(tally.values(), key=lambda entry: entry.count)

    def describe(self) -> str:
        """'; <the dominant reason>' for an error message, or '' when nothing was rejected."""
        entry = self.dominant()
        return "" if entry is None else "; " + entry.describe()
