"""A small text progress bar on stderr for long runs: flight i of n and its control step.

On a terminal the bar redraws in place (carriage return) whenever it gains a cell, so a
2,000-step flight costs at most `width` writes. When the stream is not a terminal (a log file, a
CI job, a test capturing stderr) it writes one finished line per flight instead, so logs stay short.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TextIO

DEFAULT_WIDTH = 24
FILLED, EMPTY = "#", "."

StepCallback = Callable[[int, int], None]
"""progress(step, steps): `step` of `steps` control steps are done (simulate's callback)."""


def render_bar(done: int, total: int, width: int = DEFAULT_WIDTH) -> str:
    """`[####....]` with done/total of `width` cells filled (total <= 0 counts as done)."""
    cells = width if total <= 0 else min(width, max(0, done * width // total))
    return "[" + FILLED * cells + EMPTY * (width - cells) + "]"


class ProgressBar:
    """Progress of `flights` flights, one after another, written to `stream` (default stderr).

    Call `flight(label)` before each flight and pass the returned callback to simulate(); call
    `close()` at the end (or before printing an error) to end the bar's line.
    """

    def __init__(
        self,
        flights: int,
        stream: TextIO | None = None,
        *,
        width: int = DEFAULT_WIDTH,
        interactive: bool | None = None,
    ) -> None:
        if flights < 1:
            raise ValueError(f"flights must be >= 1, got {flights!r}")
        if width < 1:
            raise ValueError(f"width must be >= 1, got {width!r}")
        self.flights, self.width = flights, width
        self.stream = stream if stream is not None else sys.stderr
        self.interactive = self.stream.isatty() if interactive is None else interactive
        self.index, self.label = 0, ""
        self._cells = -1
        self._line_open = False

    def flight(self, label: str) -> StepCallback:
        """Start the next flight, named `label` (e.g. "pulse-wind/mpc"); returns its callback."""
        if self.index >= self.flights:
            raise ValueError(f"all {self.flights} flights already started, got {label!r}")
        self.index += 1
        self.label, self._cells = label, -1
        return self.update

    def line(self, step: int, steps: int) -> str:
        """The text of the bar for `step` of `steps` of the current flight."""
        digits = len(str(self.flights))
        return (
            f"{render_bar(step, steps, self.width)} flight {self.index:>{digits}}/"
            f"{self.flights} {self.label}  step {step}/{steps}"
        )

    def update(self, step: int, steps: int) -> None:
        """Record that `step` of `steps` control steps of the current flight are done."""
        cells = self.width if steps <= 0 else step * self.width // steps
        finished = step >= steps
        if self.interactive and (cells != self._cells or finished):
            self.stream.write("\r" + self.line(step, steps))
            self._line_open = True
            if finished:
                self._end_line()
            self.stream.flush()
        elif finished and not self.interactive:
            self.stream.write(self.line(step, steps) + "\n")
            self.stream.flush()
        self._cells = cells

    def close(self) -> None:
        """End a half-drawn line, so that what is printed next starts on its own line."""
        if self._line_open:
            self._end_line()
            self.stream.flush()

    def _end_line(self) -> None:
        self.stream.write("\n")
        self._line_open = False
