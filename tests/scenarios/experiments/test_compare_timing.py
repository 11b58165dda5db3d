"""compare's text names the flight computer's warnings of its runs (none on ideal)."""

from __future__ import annotations

from quadcosim.scenarios.experiments.compare_summary import timing_warnings
from quadcosim.scenarios.experiments.comparison import Comparison
from quadcosim.scenarios.flight.flight_record import FlightRecord
from quadcosim.scenarios.flight.fly import RunResult


def _run(controller: str, timing: dict | None = None) -> RunResult:
    extra = {} if timing is None else {"timing": timing}
    return RunResult("figure8", controller, "inproc", 0, "x", {}, FlightRecord(1), 0.01, **extra)


def test_each_warning_is_named_by_its_flight_and_ideal_runs_say_nothing() -> None:
    late = {"flight_computer": "paper", "warnings": ["mpc missed 63 % of its deadlines"]}
    comparison = Comparison((_run("pid"), _run("mpc", late)), (), ("pid", "mpc"), None)
    assert timing_warnings(comparison) == [
        "",
        "Flight computer:",
        "  figure8/mpc: mpc missed 63 % of its deadlines",
    ]
    assert timing_warnings(Comparison((_run("pid"),), (), ("pid",), None)) == []
