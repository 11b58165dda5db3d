"""The paper Monte Carlo campaign's evidence: fly it, store its statistics, render the docs' tables.

    python tools/campaign_results.py fly [--out DIR]   fly `paper-monte-carlo` (1,400 flights of
                                                        20 s, every core) into DIR and store its
                                                        stats.json (docs/results/, STORED)
    python tools/campaign_results.py store DIR          store DIR/stats.json of a campaign run
                                                        of `paper-monte-carlo` (e.g. by
                                                        `quadcosim campaign run`) instead
    python tools/campaign_results.py render            rewrite the generated tables in
                                                        docs/controllers.md from that file
    python tools/campaign_results.py check             exit 1 when they are out of date

The tables sit between `<!-- campaign:NAME -->` and `<!-- /campaign -->`. `quadcosim compare`
stays a fast single-seed run; these tables are the many-seed answer (docs/controllers.md).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from marked_blocks import render_blocks, write_or_check

from quadcosim.scenarios.campaign.paired_tests import SIGNIFICANCE
from quadcosim.scenarios.campaign.report_document import markdown_table
from quadcosim.scenarios.campaign.report_wording import format_p
from quadcosim.scenarios.campaign.stats_document import STATUSES

ROOT = Path(__file__).resolve().parent.parent
STORED = ROOT / "docs" / "results" / "paper-monte-carlo.json"
DOC = ROOT / "docs" / "controllers.md"
BEGIN, END = "<!-- campaign:{name} -->", "<!-- /campaign -->"
CAMPAIGN = "paper-monte-carlo"
HEADLINE = (
    ("figure8", "rmse_m", "figure-8 RMSE"),
    ("figure8", "rmse_settled_m", "figure-8 RMSE after 2 s"),
    ("pulse-wind", "peak_deviation_m", "pulse peak"),
    ("continuous-wind", "steady_state_error_m", "continuous-wind steady state"),
    ("mismatch", "rmse_m", "mismatch RMSE"),
    ("figure8", "mpc_trigger_rate", "figure-8 trigger rate"),
)
"""(scenario, metric, column): flight metrics only; solve times are in docs/benchmarks.md, from
runs on a quiet machine."""
SCENARIO_METRIC = {
    "figure8": "rmse_m",
    "pulse-wind": "peak_deviation_m",
    "continuous-wind": "steady_state_error_m",
    "mismatch": "rmse_m",
}
"""The metric each paper scenario is judged by (the paper's Tables 1–3)."""
CHALLENGERS = {
    "parallel-of": ("pid", "mpc-of", "cascade-of"),
    "parallel": ("pid", "mpc", "cascade"),
}


def fly(out: Path) -> None:
    from quadcosim.scenarios.campaign.runner import CampaignRequest, run_campaign

    outcome = run_campaign(CampaignRequest(CAMPAIGN, out))
    print(f"{outcome.flown} flights, {outcome.wall_s:.0f} s; statuses {outcome.statuses}")
    store(out)


def store(folder: Path) -> None:
    document = json.loads((folder / "campaign.json").read_text(encoding="utf-8"))
    if document["campaign"]["description"] != _shipped_description():
        raise SystemExit(f"{folder} holds another campaign than {CAMPAIGN}")
    STORED.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(folder / "stats.json", STORED)
    print(f"stored {STORED}")


def _shipped_description() -> str:
    from quadcosim.scenarios.campaign.spec import load_campaign

    return load_campaign(CAMPAIGN).description


def _group(stats: Mapping[str, Any], scenario: str, controller: str) -> Mapping[str, Any]:
    for group in stats["groups"]:
        if (group["scenario"], group["controller"]) == (scenario, controller):
            return group
    raise KeyError((scenario, controller))


def _number(value: float | None, metric: str) -> str:
    if value is None:
        return "–"
    if metric == "mpc_trigger_rate":
        return f"{100.0 * value:.1f} %"
    return f"{1000.0 * value:.1f}"  # metres shown in mm


def _median_cell(group: Mapping[str, Any], metric: str) -> str:
    summary = group["metrics"].get(metric, {})
    median, interval = summary.get("median"), summary.get("median_ci95")
    if median is None:
        return "–"
    if interval is None:
        return _number(median, metric)
    low, high = (_number(value, metric) for value in interval)
    return f"{_number(median, metric)} [{low}, {high}]"


def medians_table(stats: Mapping[str, Any]) -> str:
    header = ["controller", *(f"{label}{'' if m.startswith('mpc') else ' mm'}"
                              for _, m, label in HEADLINE)]  # fmt: skip
    rows = [
        [controller, *(_median_cell(_group(stats, s, controller), m) for s, m, _ in HEADLINE)]
        for controller in stats["controllers"]
    ]
    return markdown_table(header, rows)


def _pair(stats: Mapping[str, Any], scenario: str, metric: str, a: str, b: str) -> dict | None:
    for record in stats["paired"]:
        if (record["scenario"], record["metric"]) != (scenario, metric):
            continue
        if (record["a"], record["b"]) == (a, b):
            return record
        if (record["a"], record["b"]) == (b, a):  # the same test seen from the other side
            flipped = dict(record, a=a, b=b, median_diff=_negate(record["median_diff"]))
            interval = record["ci95"]
            flipped["ci95"] = None if interval is None else [-interval[1], -interval[0]]
            return flipped
    return None


def _negate(value: float | None) -> float | None:
    return None if value is None else -value


def verdict(record: Mapping[str, Any] | None) -> str:
    """ "better" / "worse" (a against b, lower is better) / "no difference" at p_holm < 0.05."""
    if record is None or record["median_diff"] is None or record["p_holm"] is None:
        return "not compared"
    if record["p_holm"] >= SIGNIFICANCE or record["median_diff"] == 0.0:
        return "no difference"
    return "better" if record["median_diff"] < 0.0 else "worse"


def paired_table(stats: Mapping[str, Any]) -> str:
    rows = []
    for a, others in CHALLENGERS.items():
        for scenario, metric in SCENARIO_METRIC.items():
            for b in others:
                record = _pair(stats, scenario, metric, a, b)
                if record is None:
                    continue
                interval = record["ci95"] or [None, None]
                rows.append([
                    f"{a} − {b}", f"{scenario} {metric}",
                    f"{_number(record['median_diff'], metric)} "
                    f"[{_number(interval[0], metric)}, {_number(interval[1], metric)}]",
                    format_p(record["p_holm"]), str(record["n"]), verdict(record),
                ])  # fmt: skip
    header = ["pair", "scenario, metric", "median paired difference mm [95 % CI]", "p_holm",
              "n", f"{'a'} is"]  # fmt: skip
    return markdown_table(header, rows)


def flights_line(stats: Mapping[str, Any]) -> str:
    flights = stats["flights"]
    parts = ", ".join(f"{flights[k]} {k}" for k in STATUSES)
    return (
        f"{flights['total']} flights ({parts}); quadcosim {stats['version']}; "
        f"bootstrap {stats['bootstrap']['n_resamples']} resamples, seed "
        f"{stats['bootstrap']['seed']}, percentile method."
    )


def tables(stats: Mapping[str, Any]) -> dict[str, str]:
    return {
        "flights": flights_line(stats),
        "medians": medians_table(stats),
        "paired": paired_table(stats),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("fly", "store", "render", "check"))
    parser.add_argument("folder", nargs="?", type=Path, help="store: the campaign's folder")
    parser.add_argument("--out", type=Path, help="the campaign's folder (fly; default: a temp dir)")
    args = parser.parse_args(argv)
    if args.action == "store":
        if args.folder is None:
            parser.error("store needs the campaign's folder")
        store(args.folder)
    if args.action == "fly":
        if args.out is not None:
            fly(args.out)
        else:
            with tempfile.TemporaryDirectory(prefix="quadcosim-mc-") as folder:
                fly(Path(folder))
    stats = json.loads(STORED.read_text(encoding="utf-8"))
    rendered = render_blocks(DOC.read_text(encoding="utf-8"), tables(stats), BEGIN, END)
    command = "python tools/campaign_results.py render"
    return write_or_check(DOC, rendered, args.action == "check", command)


if __name__ == "__main__":
    sys.exit(main())
