"""What one task activation costs on a flight computer's processor: the work counters the
controllers count, and the cost [µs] of a set of them on a named target.

The counters are what the code that does the work counts (controller/task_programs.py), one
Mapping[str, float] per activation; WORK_COUNTERS names and explains each. `activation_cost`
gives the pure cost function of a target: counters -> µs, the same counters giving the same
cost on every run and machine.

PROVISIONAL: the per-unit costs below are rough figures derived from the published points in
docs/scheduling.md ("Provisional costs") so the scheduler can fly before the calibrated cost
model (issue 20's per-target costs, calibrated on an emulated MCU) lands; this module is
then the one place that switches to it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

from quadcosim.errors import InputError
from quadcosim.registry import FLIGHT_COMPUTER_NAMES, IDEAL_FLIGHT_COMPUTER
from quadcosim.units import NS_PER_US

WORK_COUNTERS = MappingProxyType(
    {
        "sample": "the activation read the sampled vehicle state (once per activation that does)",
        "pid_axis": "one axis of a PID update (the position loop: three)",
        "fuzzy_lookup": "one bilinear look-up in a 2-D fuzzy table",
        "inversion": "thrust and attitude from a desired acceleration (trigonometry)",
        "attitude_axis": "one axis of the attitude PD",
        "blend": "the parallel controller's fusion of four inputs",
        "mixer": "one mixer call: U1..U4 to f1..f4 with saturation",
        "output": "one write of four rotor thrusts to the motors",
        "qp_solve": "one QP solve's fixed work (new linear cost, checks, copying the solution)",
        "qp_iteration": "one ADMM iteration",
        "qp_iteration_nonzeros": "per iteration, the nonzeros of P and A (the KKT solve's work)",
        "qp_iteration_vector": "per iteration, variables + constraints (the vector updates)",
        "qp_factorization": "one factorisation of the KKT matrix (a step-size update)",
        "dense_mac": "one multiply-accumulate of dense linear algebra (gradient, reference)",
    }
)
"""Every work counter: name -> what one count is."""

Counters = Mapping[str, float]
ActivationCost = Callable[[Counters], float]
"""A target's cost function: an activation's counters -> its execution time [µs]."""


@dataclass(frozen=True)
class UnitCosts:
    """A target's cost of one count of each work counter [µs], and where the figures come
    from."""

    name: str
    unit_cost_us: Mapping[str, float]
    source: str

    def __post_init__(self) -> None:
        every = {key: self.unit_cost_us.get(key, 0.0) for key in WORK_COUNTERS}
        object.__setattr__(self, "_units", every)  # every counter's unit cost, 0 where none
        unknown = set(self.unit_cost_us) - set(WORK_COUNTERS)
        if unknown:
            raise ValueError(f"target {self.name!r}: unknown work counters {sorted(unknown)}")
        for key, value in self.unit_cost_us.items():
            if not value >= 0.0:
                raise ValueError(f"target {self.name!r}: {key} must be >= 0 µs, got {value!r}")

    def cost_us(self, counters: Counters) -> float:
        """Execution time [µs] of an activation that did `counters` (KeyError names an
        unknown counter)."""
        units = self._units
        total = 0.0
        try:
            for key, count in counters.items():
                total += count * units[key]
        except KeyError as error:
            raise KeyError(f"unknown work counter {error.args[0]!r}") from None
        return total


_M4_168MHZ = {
    "sample": 2.0,
    "pid_axis": 0.3,
    "fuzzy_lookup": 1.0,
    "inversion": 4.0,
    "attitude_axis": 0.3,
    "blend": 0.2,
    "mixer": 0.6,
    "output": 1.0,
    "qp_solve": 20.0,
    "qp_iteration": 2.0,
    "qp_iteration_nonzeros": 0.04,
    "qp_iteration_vector": 0.15,
    "qp_factorization": 400.0,
    "dense_mac": 0.024,
}
M7_SPEEDUP = 3.5
"""Cortex-M7 at 480 MHz against the M4F at 168 MHz: 2.9x the clock, dual issue, caches."""
PAPER_SCALE = 2.2
"""The paper's platform against the M4 figures: a figure-8 solve of the full MPC then costs
about the paper's 2.134 ms mean."""


def _scaled(table: Mapping[str, float], factor: float) -> dict[str, float]:
    return {key: value * factor for key, value in table.items()}


PROVISIONAL_TARGETS = MappingProxyType(
    {
        IDEAL_FLIGHT_COMPUTER: UnitCosts(IDEAL_FLIGHT_COMPUTER, {}, "zero compute time"),
        "stm32f405": UnitCosts(
            "stm32f405", _M4_168MHZ, "provisional: Cortex-M4F 168 MHz, OSQP h20 ~850 µs/solve"
        ),
        "stm32h743": UnitCosts(
            "stm32h743", _scaled(_M4_168MHZ, 1.0 / M7_SPEEDUP), "provisional: M4 figures / 3.5"
        ),
        "paper": UnitCosts("paper", _scaled(_M4_168MHZ, PAPER_SCALE), "provisional: M4 x 2.2"),
    }
)
"""The shipped targets' provisional unit costs (module doc)."""


def activation_cost(target: str) -> ActivationCost:
    """The cost function of a shipped target by name (registry.FLIGHT_COMPUTER_NAMES);
    InputError listing the known ones for another name."""
    if target not in PROVISIONAL_TARGETS:
        raise InputError(
            f"unknown flight computer {target!r}; choose one of {', '.join(FLIGHT_COMPUTER_NAMES)}"
        )
    return PROVISIONAL_TARGETS[target].cost_us


def cost_ns(cost: ActivationCost, counters: Counters) -> int:
    """An activation's cost in whole nanoseconds (rounded up: a job never runs shorter than
    its modelled time)."""
    us = cost(counters)
    if not us >= 0.0:
        raise ValueError(f"an activation's cost must be >= 0 µs, got {us!r} for {dict(counters)}")
    return math.ceil(us * NS_PER_US)
