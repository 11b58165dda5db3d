"""One figure to draw: its plot function, its data, its file, its title and its expected cost;
and the plan of a figure before its data (FigurePlan): what a drawing process sketches early."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any


def sketch_key(sketch: Callable[[str], Any], title: str) -> tuple[str, str]:
    """What a sketched figure and its job share: the sketch function's name and the title."""
    return f"{sketch.__module__}.{sketch.__qualname__}", title


@dataclass(frozen=True)
class FigurePlan:
    """A figure expected before its data exists: `sketch(title)` builds all of it that does not
    depend on the data (flight_plots.py); cost as FigureJob's."""

    sketch: Callable[[str], Any]
    title: str
    cost: float = 1.0

    @property
    def key(self) -> tuple[str, str]:
        return sketch_key(self.sketch, self.title)


@dataclass(frozen=True)
class FigureJob:
    """One figure: `plot(data, path, title)` writes it; cost: its expected drawing time in
    panels (a panel of a time-series figure ≈ 1). sketch: the function that builds the figure
    before its data (then `plot(data, path, title, sketched)` fills what it built), or None."""

    plot: Callable[..., Path]
    data: Any
    path: Path
    title: str
    cost: float = 1.0
    sketch: Callable[[str], Any] | None = None

    @property
    def key(self) -> tuple[str, str] | None:
        """The key of the FigurePlan this job fills, or None if it has no sketch."""
        return None if self.sketch is None else sketch_key(self.sketch, self.title)

    def draw(self, sketched: Any = None) -> Path:
        """Write the figure, filling `sketched` (what self.sketch built) if given."""
        if sketched is None:
            return self.plot(self.data, self.path, self.title)
        return self.plot(self.data, self.path, self.title, sketched)
