"""What one task activation costs on a flight computer: its work (timing/work.py, counted by
the code that did it) priced by the target's cost model (timing/cost_model.py, the target read
by timing/targets.py), in whole nanoseconds for the scheduler.

`activation_cost(target)` is the one place the executive meets the cost model: a pure function
of an activation's work, the same work giving the same cost on every run and machine.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable

from quadcosim.timing.cost_model import cost_us
from quadcosim.timing.targets import load_flight_computer
from quadcosim.timing.work import StepWork
from quadcosim.units import NS_PER_US

ActivationCost = Callable[[StepWork], float]
"""A target's cost function: an activation's work -> its execution time [µs]."""


def activation_cost(target: str | os.PathLike[str]) -> ActivationCost:
    """The cost function of a target by name (`ideal`, a shipped one) or target file's path;
    the loader's InputError, naming the known targets or the file and key, otherwise.

    It remembers each work's cost: a pure function of a frozen StepWork, and the same few
    works come back every period (the PID path's every time, a solve's for each iteration
    count), where pricing one anew costs more than the rest of the executive's period."""
    computer = load_flight_computer(target)

    @functools.cache
    def cost(work: StepWork) -> float:
        return cost_us(computer, work)

    return cost


def cost_ns(cost: ActivationCost, work: StepWork) -> int:
    """An activation's cost in whole nanoseconds (rounded up: a job never runs shorter than
    its modelled time)."""
    us = cost(work)
    if not us >= 0.0:
        raise ValueError(f"an activation's cost must be >= 0 µs, got {us!r} for {work}")
    return math.ceil(us * NS_PER_US)
