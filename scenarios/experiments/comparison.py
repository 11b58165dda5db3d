"""The flights of one comparison (`quadcosim compare`), as its tables and figures read them."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from quadcosim.scenarios.experiments import paper
from quadcosim.scenarios.flight.flight_record import FlightRecord
from quadcosim.scenarios.spec.scenario import Scenario

if TYPE_CHECKING:
    from quadcosim.scenarios.flight.fly import RunResult


@dataclass(frozen=True)
class Comparison:
    """The flights of one comparison, scenario-major, and what they were flown on."""

    runs: tuple[RunResult, ...]
    scenarios: tuple[Scenario, ...]
    controllers: tuple[str, ...]
    duration_s: float | None
    """The --duration override [s], None for the scenarios' own durations."""
    missing: tuple[tuple[str, str], ...] = ()
    """(scenario, controller) of the flights not flown, because the comparison was interrupted."""

    def find(self, scenario: str, controller: str) -> RunResult | None:
        return next(
            (r for r in self.runs if (r.scenario, r.controller) == (scenario, controller)), None
        )

    def records(
        self, scenario: str, controllers: Sequence[str] | None = None
    ) -> dict[str, FlightRecord]:
        """controller -> record of the flights on `scenario` that have more than one step."""
        found = (self.find(scenario, c) for c in controllers or self.controllers)
        return {r.controller: r.record for r in found if r is not None and r.steps > 1}

    def aborted(self) -> list[RunResult]:
        return [r for r in self.runs if not r.completed]

    def metrics_lookup(self) -> dict[tuple[str, str], dict[str, float]]:
        """(scenario, controller) -> metrics of the completed flights, plus degradation_pct."""
        lookup = {(r.scenario, r.controller): dict(r.metrics) for r in self.runs if r.completed}
        for (scenario, controller), metrics in lookup.items():
            if scenario == "mismatch":
                metrics["degradation_pct"] = paper.degradation_pct(lookup, controller)
        return lookup
