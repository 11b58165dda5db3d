"""The campaign's progress line: done / total, failures, flights per second and ETA.

On a terminal it redraws in place at most every REDRAW_S; elsewhere (a log, CI) it writes a
line every LOG_EVERY_S and one at the end, so logs stay short.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from quadcosim.scenarios.flight.flight_record import COMPLETED
from quadcosim.scenarios.output.progress_bar import render_bar

REDRAW_S = 0.2
LOG_EVERY_S = 10.0


def progress_text(done: int, total: int, failed: int, elapsed_s: float) -> str:
    """`[####....] 120/800 flights  2 not completed  14.2 flights/s  ETA 48 s`."""
    rate = done / elapsed_s if elapsed_s > 0.0 else 0.0
    eta = f"ETA {(total - done) / rate:.0f} s" if rate > 0.0 and done < total else ""
    parts = [f"{render_bar(done, total)} {done}/{total} flights"]
    if failed:
        parts.append(f"{failed} not completed")
    parts.append(f"{rate:.1f} flights/s")
    if eta:
        parts.append(eta)
    return "  ".join(parts)


class CampaignProgress:
    """Counts rows as they arrive and shows the progress line on `stream` (default stderr)."""

    def __init__(
        self, total: int, stream: TextIO | None = None, *, interactive: bool | None = None
    ) -> None:
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.interactive = self.stream.isatty() if interactive is None else interactive
        self.done = self.failed = 0
        self._start = time.monotonic()
        self._shown = -float("inf")
        self._open = False

    def note(self, text: str) -> None:
        """A line of its own (e.g. the cluster's dashboard address)."""
        self._end_line()
        self.stream.write(text + "\n")
        self.stream.flush()

    def row(self, row: dict[str, object]) -> None:
        """One flight finished."""
        self.done += 1
        self.failed += row.get("status") != COMPLETED
        now = time.monotonic()
        every = REDRAW_S if self.interactive else LOG_EVERY_S
        if now - self._shown >= every or self.done == self.total:
            self._shown = now
            self._show(progress_text(self.done, self.total, self.failed, now - self._start))

    def close(self) -> None:
        self._end_line()

    def _show(self, text: str) -> None:
        if self.interactive:
            self.stream.write("\r" + text)
            self._open = True
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def _end_line(self) -> None:
        if self._open:
            self.stream.write("\n")
            self._open = False
