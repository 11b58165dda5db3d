"""Step length from the times the controller is called with: explicit, no hidden clock."""

from __future__ import annotations

import math


class StepClock:
    """dt = t - t_previous; the first call (or after reset) uses the nominal period."""

    def __init__(self, nominal_period_s: float) -> None:
        self.nominal_period_s = nominal_period_s
        self._last_s = math.nan

    def reset(self) -> None:
        self._last_s = math.nan

    @property
    def last_s(self) -> float:
        """The time [s] of the previous call (NaN: none since reset); settable, for compiled code
        that advances the clock for the controller (controller/compiled_twins.py)."""
        return self._last_s

    @last_s.setter
    def last_s(self, t_s: float) -> None:
        self._last_s = t_s

    def advance(self, t_s: float) -> float:
        """dt [s] since the previous call; ValueError when time does not move forward."""
        dt = self.nominal_period_s if self._last_s != self._last_s else t_s - self._last_s
        if not dt > 0.0:
            raise ValueError(
                f"controller called with t = {t_s!r} s after t = {self._last_s!r} s: dt must be > 0"
            )
        self._last_s = t_s
        return dt
