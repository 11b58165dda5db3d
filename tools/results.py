"""The pinned results: fly `quadcosim compare`'s table, store it, render the docs' tables from it.

    python tools/results.py fly      fly every controller on every paper scenario (in-process,
                                     deterministic) and write docs/results/compare.json (its
                                     "tolerance" block is kept: tools/pin_tolerance.py makes it)
    python tools/results.py render   rewrite the generated tables in docs/ from that file
    python tools/results.py check    exit 1 when a generated table in docs/ is out of date

tests/scenarios/experiments/test_pinned_results.py flies the same table and compares it with the
file within the pin's tolerances (`moved`), so a change that moves a published number must update
the pin on purpose. A flight is bit-identical run to run on one machine, not across CPUs (numpy's
and OpenBLAS's kernels, glibc's libm and the compiler's FMA contraction differ), so each metric may
differ from its pinned value by at most its "relative" tolerance, the pin's "factor" (10) times the
spread that floating point alone causes on one machine, measured by tools/pin_tolerance.py; a
discrete metric (EVENTS) by at most its "events" events instead.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import NamedTuple

from marked_blocks import render_blocks

from quadcosim.scenarios.flight.metrics import FLIGHT_METRICS

ROOT = Path(__file__).resolve().parent.parent
PIN_FILE = ROOT / "docs" / "results" / "compare.json"
PINNED_METRICS = FLIGHT_METRICS
"""Every tracking metric and the trigger rate: what the flight decides, not how fast it ran."""
TOLERANCE_KEY = "tolerance"
EVENTS = {
    "mpc_trigger_rate": "one MPC evaluation: 1 / the flight's control steps",
    "recovery_time_s": "one control step: the scenario's control period [s]",
}
"""The discrete metrics, and the event each moves by: one more or one fewer solve, the recovery
one sample earlier or later. Their tolerance is a number of events, not a relative one."""

Table = dict[str, dict[str, dict[str, float | None]]]
"""scenario -> controller -> pinned metric -> value (None for NaN: not applicable)."""


def fly_table() -> Table:
    """The compare table flown here and now, in-process."""
    from quadcosim.scenarios.experiments.compare import run_compare

    comparison = run_compare()
    table: Table = {}
    for run in comparison.runs:
        table.setdefault(run.scenario, {})[run.controller] = table_cell(run.metrics)
    return table


def table_cell(metrics: dict[str, float]) -> dict[str, float | None]:
    """A flight's pinned metrics as the table holds them (None for NaN)."""
    values = {name: metrics[name] for name in PINNED_METRICS}
    return {name: (None if value != value else float(value)) for name, value in values.items()}


def write_pin(table: Table, tolerance: dict | None = None) -> None:
    """Write the pin: these flights, and `tolerance` (None: the pin's present one, if any)."""
    if tolerance is None and PIN_FILE.exists():
        tolerance = read_pin().get(TOLERANCE_KEY)
    document = {
        "what": "quadcosim compare, every controller on every paper scenario, in-process",
        "made_by": "python tools/results.py fly",
        "metrics": list(PINNED_METRICS),
        **({TOLERANCE_KEY: tolerance} if tolerance is not None else {}),
        "flights": table,
    }
    PIN_FILE.parent.mkdir(parents=True, exist_ok=True)
    PIN_FILE.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")


def read_pin() -> dict:
    return json.loads(PIN_FILE.read_text(encoding="utf-8"))


# ---- the pin's tolerance -------------------------------------------------------------------
def event_size(scenario: str, metric: str) -> float:
    """The size of one event of a discrete metric (EVENTS) in the scenario's flights."""
    from quadcosim.scenarios.spec.scenario import load_scenario

    loaded = load_scenario(scenario)
    return 1.0 / loaded.steps if metric == "mpc_trigger_rate" else loaded.control_period_s


def events_between(a: float, b: float, size: float) -> int:
    """How many events of `size` apart two values of a discrete metric are (on its grid)."""
    return round(abs(b - a) / size)


class Deviation(NamedTuple):
    """One flown metric against its pinned value; `excess` is the difference over what the
    tolerance allows (> 1: moved; inf: one of them is None, the other not)."""

    scenario: str
    controller: str
    metric: str
    pinned: float | None
    flown: float | None
    excess: float


def deviations(pinned: Table, flown: Table, tolerance: dict) -> list[Deviation]:
    """Every flown metric of the pinned flights (those in both tables) against the pinned
    value, under the pin's tolerance block (its "metrics": per metric "relative" or "events")."""
    allowed = tolerance["metrics"]
    found = []
    for scenario, controllers in pinned.items():
        for controller, metrics in controllers.items():
            if controller not in flown.get(scenario, {}):
                continue
            for name, expected in metrics.items():
                actual = flown[scenario][controller][name]
                excess = _excess(scenario, name, expected, actual, allowed[name])
                found.append(Deviation(scenario, controller, name, expected, actual, excess))
    return found


def difference(scenario: str, metric: str, pinned: float | None, flown: float | None) -> float:
    """How far `flown` is from `pinned`: relative to it, or in events for a discrete metric
    (EVENTS); inf when only one of them is None."""
    if pinned is None or flown is None:
        return 0.0 if pinned is flown else math.inf
    if metric in EVENTS:
        return float(events_between(pinned, flown, event_size(scenario, metric)))
    gap = abs(flown - pinned)
    return gap / abs(pinned) if pinned else (0.0 if gap == 0.0 else math.inf)


def _excess(scenario: str, metric: str, pinned, flown, allowed: dict) -> float:
    apart = difference(scenario, metric, pinned, flown)
    return apart / allowed["events" if metric in EVENTS else "relative"] if apart else 0.0


def moved(pinned: Table, flown: Table, tolerance: dict) -> list[Deviation]:
    """The flown metrics beyond the pin's tolerance."""
    return [d for d in deviations(pinned, flown, tolerance) if d.excess > 1.0]


# ---- generated tables --------------------------------------------------------------------
GENERATED_IN = ("README.md", "docs/controllers.md")
"""Files holding generated tables between `<!-- results:NAME -->` and `<!-- /results -->`."""
BEGIN, END = "<!-- results:{name} -->", "<!-- /results -->"
CONTROLLER_LABELS = {
    "pid": "(A) PID",
    "mpc": "(B) MPC",
    "cascade": "(C) cascade",
    "parallel": "(D) parallel",
}
HEADLINE = (
    ("figure8", "rmse_m", "figure-8 RMSE m"),
    ("figure8", "rmse_settled_m", "figure-8 RMSE after 2 s m"),
    ("pulse-wind", "peak_deviation_m", "pulse peak m"),
    ("pulse-wind", "recovery_time_s", "pulse recovery s"),
    ("continuous-wind", "steady_state_error_m", "continuous-wind steady-state m"),
    ("mismatch", "rmse_m", "mismatch RMSE m"),
    ("figure8", "mpc_trigger_rate", "figure-8 MPC trigger rate"),
)


def _cell(value: float | None, metric: str, digits: int = 4) -> str:
    """A number for a table: "–" for none, the trigger rate in %, seconds to 0.01 s."""
    if value is None:
        return "–"
    if metric == "mpc_trigger_rate":
        return f"{100.0 * value:.1f} %"
    return f"{value:.2f}" if metric == "recovery_time_s" else f"{value:.{digits}f}"


def _ours_and_paper(flights: dict, scenario: str, controller: str, metric: str) -> str:
    from quadcosim.scenarios.experiments.paper import paper_value

    ours = _cell(flights[scenario][controller][metric], metric)
    paper = paper_value(scenario, controller, metric)
    return ours if paper is None else f"{ours} ({_cell(paper, metric, digits=3)})"


def _markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join([*lines, *("| " + " | ".join(row) + " |" for row in rows)])


def tables(pin: dict) -> dict[str, str]:
    """Every generated table by name, from the pinned document."""
    flights = pin["flights"]
    controllers = list(next(iter(flights.values())))
    headline = _markdown(
        ["controller", *(label for _, _, label in HEADLINE)],
        [
            [CONTROLLER_LABELS.get(c, c)]
            + [_ours_and_paper(flights, s, c, m) for s, m, _ in HEADLINE]
            for c in controllers
        ],
    )
    rmse = _markdown(
        ["controller", *flights],
        [
            [CONTROLLER_LABELS.get(c, c)]
            + [_ours_and_paper(flights, s, c, "rmse_m") for s in flights]
            for c in controllers
        ],
    )
    return {"headline": headline, "rmse": rmse}


def render(text: str, generated: dict[str, str]) -> str:
    """text with the content between each table's markers replaced by the generated table."""
    return render_blocks(text, generated, BEGIN, END)


def stale_files() -> list[str]:
    """The files whose generated tables differ from the pin."""
    generated = tables(read_pin())
    stale = []
    for name in GENERATED_IN:
        text = (ROOT / name).read_text(encoding="utf-8")
        if render(text, generated) != text:
            stale.append(name)
    return stale


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("fly", "render", "check"))
    args = parser.parse_args(argv)
    if args.action == "fly":
        write_pin(fly_table())
        print(f"wrote {PIN_FILE}")
    if args.action in ("fly", "render"):
        generated = tables(read_pin())
        for name in GENERATED_IN:
            path = ROOT / name
            path.write_text(render(path.read_text(encoding="utf-8"), generated), encoding="utf-8")
        print(f"rendered the tables in {', '.join(GENERATED_IN)}")
        return 0
    stale = stale_files()
    if stale:
        print(f"out of date: {', '.join(stale)} (python tools/results.py render)")
        return 1
    print("every generated table matches docs/results/compare.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
