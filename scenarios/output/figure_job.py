"""One figure to draw: its plot function, its data, its file, its title and its expected cost."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class FigureJob:
    """One figure: `plot(data, path, title)` writes it; cost: its expected drawing time in
    panels (a panel of a time-series figure ≈ 1)."""

    plot: Callable[[Any, Path, str], Path]
    data: Any
    path: Path
    title: str
    cost: float = 1.0

    def draw(self, blank: Any = None) -> Path:
        """Write the figure; blank: its figure sketched before the data (figure_blanks.py)."""
        if blank is None:
            return self.plot(self.data, self.path, self.title)
        return self.plot(self.data, self.path, self.title, blank=blank)
