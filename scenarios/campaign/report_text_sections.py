"""The campaign report's sections of words and tables: what was flown, paired tests, Sobol, summary.

Each section is a function of campaign.json, stats.json and (for what was flown) the flights
table's columns, and returns report blocks (report_document.py).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from quadcosim.scenarios.campaign.journal import TABLE_FOLDER
from quadcosim.scenarios.campaign.paired_tests import SIGNIFICANCE
from quadcosim.scenarios.campaign.report_document import Block, Bullets, Heading, Paragraph, Table
from quadcosim.scenarios.campaign.report_wording import (
    MINUS,
    REPORT_METRICS,
    display_unit,
    estimate_text,
    factor_text,
    format_numbers,
    group_header,
    group_label,
    levels_text,
    paired_sentence,
    shown_metrics,
    unit_label,
    where_text,
)
from quadcosim.scenarios.campaign.row_groups import rows_of
from quadcosim.scenarios.campaign.stats_document import STATS_FILE, STATUSES
from quadcosim.scenarios.flight.flight_record import COMPLETED
from quadcosim.scenarios.flight.metrics import TIMING_METRICS

MAX_LISTED = 50
"""A list of flights or groups shows at most this many items, then says how many more."""


def _at_most(items: Sequence[str], source: str) -> list[str]:
    """The first MAX_LISTED items, and "… and N more (see source)" when there are more."""
    shown = list(items[:MAX_LISTED])
    if len(items) > MAX_LISTED:
        shown.append(f"… and {len(items) - MAX_LISTED} more (see {source})")
    return shown


def flown_section(
    campaign: Mapping[str, Any], columns: Mapping[str, np.ndarray], stats: Mapping[str, Any]
) -> list[Block]:
    """What was flown: the spec, the factors, flights by status and the flights that did not
    complete, with their messages."""
    spec = campaign.get("campaign") or {}
    flights = stats["flights"]
    blocks: list[Block] = [Heading(2, "What was flown")]
    if spec.get("description"):
        blocks.append(Paragraph(str(spec["description"])))
    duration = spec.get("duration_s")
    blocks.append(
        Bullets(
            [
                "scenarios: " + ", ".join(stats["scenarios"] or spec.get("scenarios") or []),
                "controllers: " + ", ".join(stats["controllers"] or spec.get("controllers") or []),
                f"samples: {spec.get('samples', 'n/a')}, sampling: {spec.get('sampling', 'n/a')}",
                "duration: "
                + (f"{duration:g} s (every scenario)" if duration else "each scenario's own"),
                f"flights: {flights['total']} ("
                + ", ".join(f"{flights[name]} {name}" for name in STATUSES)
                + ")",
                f"quadcosim {campaign.get('version', 'n/a')}, "
                f"started {campaign.get('started', 'n/a')}",
            ]
        )
    )
    factors = spec.get("factors") or []
    if factors:
        blocks.append(Table(["factor", "drawn as"], [[f["key"], factor_text(f)] for f in factors]))
    counts = Table(
        ["scenario", "controller", *STATUSES],
        [
            [s, c, *(str(_count(columns, s, c, name)) for name in STATUSES)]
            for s in stats["scenarios"]
            for c in stats["controllers"]
        ],
    )
    blocks += [Heading(3, "Flights by status"), counts]
    blocks += _not_completed(columns, stats["grid_factors"])
    return blocks


def _count(columns: Mapping[str, np.ndarray], scenario: str, controller: str, status: str) -> int:
    return int(
        np.count_nonzero(rows_of(columns, scenario, controller) & (columns["status"] == status))
    )


def _not_completed(columns: Mapping[str, np.ndarray], grid_factors: Sequence[str]) -> list[Block]:
    rows = np.flatnonzero(columns["status"] != COMPLETED)
    if len(rows) == 0:
        return [Paragraph("Every flight completed.")]
    messages = columns.get("message", np.full(len(columns["status"]), "", dtype=object))
    items = []
    for row in rows:
        levels = {name: float(columns[name][row]) for name in grid_factors}
        where = f" ({levels_text(levels)})" if levels else ""
        items.append(
            f"{columns['scenario'][row]} / {columns['controller'][row]}, sample "
            f"{int(columns['sample'][row])}{where}: {columns['status'][row]}: {messages[row]}"
        )
    return [Heading(3, "Flights that did not complete"), Bullets(_at_most(items, TABLE_FOLDER))]


def paired_section(stats: Mapping[str, Any]) -> list[Block]:
    """The paired tests in words, per main metric."""
    blocks: list[Block] = [
        Heading(2, "Paired comparisons"),
        Paragraph(
            "Each pair of controllers on the same samples (same seed and factor values): the "
            "median of the paired differences with its bootstrap 95 % CI, the Wilcoxon "
            "signed-rank p-value, Holm-corrected over every pair, scenario and level of one "
            f"metric; significant below p_holm {SIGNIFICANCE:g}. Lower is better. Every flight "
            "metric is in stats.json."
        ),
    ]
    for metric in REPORT_METRICS:
        records = [r for r in stats["paired"] if r["metric"] == metric]
        if records:
            blocks += [Heading(3, metric), Bullets([paired_sentence(r) for r in records])]
    return blocks


def _sobol_table(stats: Mapping[str, Any], records: Sequence[Mapping[str, Any]]) -> Table:
    names = stats["sobol"]["names"]
    header = group_header(stats) + [f"{name} {kind}" for name in names for kind in ("S1", "ST")]
    rows = [
        [*group_label(r)]
        + [
            f"{r[kind][name]:.2f} ± {r[kind + '_conf'][name]:.2f}".replace("-", MINUS)
            for name in names
            for kind in ("S1", "ST")
        ]
        for r in records
    ]
    return Table(header, rows)


def sobol_section(stats: Mapping[str, Any]) -> list[Block]:
    """The first-order (S1) and total (ST) Sobol indices with their 95 % half-widths."""
    sobol = stats.get("sobol")
    if not sobol:
        return []
    blocks: list[Block] = [
        Heading(2, "Sobol indices"),
        Paragraph(
            "First-order S1 (the share of a metric's variance a factor explains alone) and total "
            "ST (alone and with the others) of each factor, ± the half-width of the 95 % CI."
        ),
    ]
    if sobol.get("reason"):
        return blocks + [Paragraph(f"Not computed: {sobol['reason']}.")]
    for metric in REPORT_METRICS:
        records = [r for r in sobol["indices"] if r["metric"] == metric]
        if records:
            blocks += [Heading(3, metric), _sobol_table(stats, records)]
    skipped = [
        f"{where_text(r['scenario'], r['levels'])} / {r['controller']} {r['metric']}: {r['reason']}"
        for r in sobol["skipped"]
        if r["metric"] in REPORT_METRICS
    ]
    if skipped:
        blocks += [Heading(3, "Not computed"), Bullets(_at_most(skipped, STATS_FILE))]
    return blocks


def _metric_table(stats: Mapping[str, Any], metric: str) -> Table:
    scale = display_unit(metric)[0]
    rows = []
    for group in stats["groups"]:
        s = group["metrics"][metric]
        spread = format_numbers([s["p5"], s["p95"]], scale)
        rows.append(
            [
                *group_label(group),
                str(s["n"]),
                str(s["n_missing"]),
                estimate_text(s["median"], s["median_ci95"], metric),
                estimate_text(s["mean"], s["mean_ci95"], metric),
                f"{spread[0]} – {spread[1]}",
            ]
        )
    header = [*group_header(stats), "n", "missing", "median", "mean", "p5 – p95"]
    return Table(header, rows)


def summary_section(stats: Mapping[str, Any]) -> list[Block]:
    """Per metric a table of the groups: n, failed, median and mean with their 95 % CIs, p5–p95;
    then the medians of the timing metrics."""
    bootstrap = stats["bootstrap"]
    blocks: list[Block] = [
        Heading(2, "Summary"),
        Paragraph(
            "Per scenario, grid level and controller: n finite values (missing: NaN, e.g. a "
            f"failed flight), median and mean with bootstrap 95 % CIs ({bootstrap['method']} "
            f"method, {bootstrap['n_resamples']} resamples), and the 5th–95th percentiles."
        ),
    ]
    for metric in shown_metrics(stats, REPORT_METRICS):
        blocks += [Heading(3, unit_label(metric)), _metric_table(stats, metric)]
    timing = shown_metrics(stats, TIMING_METRICS)
    if timing:
        rows = [
            [*group_label(g), *(format_numbers([g["metrics"][m]["median"]])[0] for m in timing)]
            for g in stats["groups"]
        ]
        blocks += [
            Heading(3, "Timing (wall clock, medians; never pair-tested)"),
            Table([*group_header(stats), *map(unit_label, timing)], rows),
        ]
    return blocks
