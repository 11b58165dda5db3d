"""A valid range of a number, with its unit: what a bound is and the one-line rule it states."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # numpy is imported where values are checked: the command line's parser
    import numpy as np  # imports this module, and stays light (tests/link/test_link_layout.py)
    from numpy.typing import ArrayLike


@dataclass(frozen=True)
class Limit:
    """low <= value <= high (low < value when low_open), in `unit`."""

    low: float
    high: float
    unit: str = ""
    low_open: bool = False

    def admits(self, values: ArrayLike) -> np.ndarray:
        """Whether each value is a finite number within the range (elementwise, the rule)."""
        import numpy as np

        array = np.asarray(values, dtype=float)
        with np.errstate(invalid="ignore"):
            above_low = array > self.low if self.low_open else array >= self.low
            return np.isfinite(array) & above_low & (array <= self.high)

    def violation(self, value: float) -> str | None:
        """What the value breaks ("must be > 0"), or None when it is within the range."""
        if self.admits(value):
            return None
        if not math.isfinite(value):
            return "must be a finite number"
        if value > self.high:
            return f"must be <= {self._bound(self.high)}"
        return f"must be {'>' if self.low_open else '>='} {self._bound(self.low)}"

    def _bound(self, bound: float) -> str:
        return f"{bound:g} {self.unit}" if self.unit and bound != 0.0 else f"{bound:g}"

    def text(self) -> str:
        """The range as docs/scenarios.md shows it, e.g. "(0, 86400] s"."""
        opening = "(" if self.low_open else "["
        unit = f" {self.unit}" if self.unit else ""
        return f"{opening}{self.low:g}, {self.high:g}]{unit}"
