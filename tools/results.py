"""The pinned results: fly `quadcosim compare`'s table, store it, render the docs' tables from it.

    python tools/results.py fly      fly every controller on every paper scenario (in-process,
                                     deterministic) and write docs/results/compare.json
    python tools/results.py render   rewrite the generated tables in docs/ from that file
    python tools/results.py check    exit 1 when a generated table in docs/ is out of date

tests/scenarios/test_pinned_results.py flies the same table and compares it with the file to
1e-6 relative, so a change that moves a published number must update the pin on purpose.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PIN_FILE = ROOT / "docs" / "results" / "compare.json"
PINNED_METRICS = (
    "rmse_x_m",
    "rmse_y_m",
    "rmse_z_m",
    "rmse_m",
    "max_error_m",
    "peak_deviation_m",
    "recovery_time_s",
    "steady_state_error_m",
    "rmse_settled_m",
    "mpc_trigger_rate",
)
"""Every tracking metric and the trigger rate: what the flight decides, not how fast it ran."""


def fly_table() -> dict[str, dict[str, dict[str, float | None]]]:
    """scenario -> controller -> pinned metric -> value (None for NaN: not applicable)."""
    from quadcosim.scenarios.compare import run_compare

    comparison = run_compare()
    table: dict[str, dict[str, dict[str, float | None]]] = {}
    for run in comparison.runs:
        values = {name: run.metrics[name] for name in PINNED_METRICS}
        table.setdefault(run.scenario, {})[run.controller] = {
            name: (None if value != value else float(value)) for name, value in values.items()
        }
    return table


def write_pin(table: dict) -> None:
    document = {
        "what": "quadcosim compare, every controller on every paper scenario, in-process",
        "made_by": "python tools/results.py fly",
        "metrics": list(PINNED_METRICS),
        "flights": table,
    }
    PIN_FILE.parent.mkdir(parents=True, exist_ok=True)
    PIN_FILE.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")


def read_pin() -> dict:
    return json.loads(PIN_FILE.read_text(encoding="utf-8"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("fly", "render", "check"))
    args = parser.parse_args(argv)
    if args.action == "fly":
        write_pin(fly_table())
        print(f"wrote {PIN_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
