"""The plant's numerical settings every part may read without loading the FMU: the internal
integration step the bench uses, and the ranges the FMU accepts (model.c checks them too)."""

from __future__ import annotations

DEFAULT_INTEGRATION_STEP_S = 0.001
"""The FMU's fixed RK4 step h_internal [s]; a control period must be a whole multiple of it."""
INTEGRATION_STEP_RANGE_S = (1e-5, 1e-2)
"""h_internal the FMU accepts [s]."""
MAX_STEPS_PER_CALL = 10_000_000
"""Internal steps one fmi2DoStep may take; a longer communication step is refused."""
MULTIPLE_TOLERANCE = 1e-9
"""Relative slack for "a whole multiple of h_internal"."""


def is_multiple_of_step(period_s: float, step_s: float = DEFAULT_INTEGRATION_STEP_S) -> bool:
    """Whether period_s [s] is a whole number (>= 1) of internal steps step_s [s]."""
    count = round(period_s / step_s)
    return count >= 1 and abs(count * step_s - period_s) <= MULTIPLE_TOLERANCE * period_s
