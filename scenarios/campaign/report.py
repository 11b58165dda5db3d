"""The campaign report: DIR/report.md and a self-contained DIR/report.html from the results.

Reads DIR/flights.parquet, DIR/campaign.json and DIR/stats.json (computed by
stats.write_stats when missing or older than the table); flies nothing. The report is a list
of blocks (headings, paragraphs, bullet lists, tables, figures) rendered twice: as Markdown,
whose figures are PNG files in DIR/report_figures/, and as HTML with the same figures embedded
as data: URIs, so report.html opens from disk with no other file and no network.

Sections: what was flown (spec, factors, flights by status, every flight that did not
complete with its message); the paired tests in words; a box plot of each main metric per
controller and scenario; each factor against the metrics with 95 % CI bands (for grid factors
the median per level, and the level at which each controller first diverged); the Sobol
indices when the campaign is sobol; per-group summary tables. Lengths in mm, times in s; a
figure's value axis ends a little above the completed flights, what lies above (diverged
flights) is drawn on its top edge.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadcosim.scenarios.campaign import stats as campaign_stats
from quadcosim.scenarios.campaign.report_plots import Panel, Series, box_plot, factor_plot
from quadcosim.scenarios.campaign.stats import (
    FLIGHTS_TABLE,
    SIGNIFICANCE,
    STATS_FILE,
    STATUSES,
    binned_median_ci,
    bootstrap_ci,
    columns_of,
    read_campaign,
    read_flights,
)
from quadcosim.scenarios.metrics import TIMING_METRICS
from quadcosim.scenarios.outputs import write_atomically

REPORT_METRICS = (
    "rmse_m",
    "max_error_m",
    "steady_state_error_m",
    "peak_deviation_m",
    "recovery_time_s",
    "rmse_settled_m",
)
"""The metrics the report shows (stats.json holds every one)."""
FACTOR_METRICS = ("rmse_m", "max_error_m")
"""The metrics drawn against each factor."""
NO_DIRECTION = frozenset({"mpc_trigger_rate"})
"""Flight metrics for which neither lower nor higher is better; lower is better for the rest."""
FACTOR_BINS = 5
AXIS_HEADROOM = 1.08
MAX_LISTED = 50
FIGURES_DIR = "report_figures"
REPORT_MD = "report.md"
REPORT_HTML = "report.html"
MINUS = "\N{MINUS SIGN}"


@dataclass(frozen=True)
class Heading:
    level: int
    text: str


@dataclass(frozen=True)
class Paragraph:
    text: str


@dataclass(frozen=True)
class Bullets:
    items: Sequence[str]


@dataclass(frozen=True)
class Table:
    header: Sequence[str]
    rows: Sequence[Sequence[str]]


@dataclass(frozen=True)
class Figure:
    name: str
    """File stem in DIR/report_figures/."""
    png: bytes
    caption: str


Block = Heading | Paragraph | Bullets | Table | Figure


# ---------------------------------------------------------------- numbers in words


def display_unit(metric: str) -> tuple[float, str]:
    """Scale and unit a metric is shown in, from its name's suffix: _m in mm, _s in s, ms."""
    if metric.endswith("_m"):
        return 1000.0, "mm"
    if metric.endswith("_s"):
        return 1.0, "s"
    if "_ms" in metric:
        return 1.0, "ms"
    return 1.0, ""


def _decimals(values: Sequence[float]) -> int:
    largest = max((abs(v) for v in values if math.isfinite(v)), default=0.0)
    if largest == 0.0:
        return 1
    return min(6, max(1, 1 - math.floor(math.log10(largest))))


def format_numbers(values: Sequence[float | None], scale: float = 1.0) -> list[str]:
    """Numbers (× scale) with one shared count of decimals, at least 2 significant digits of the
    largest; a minus sign for negatives; "n/a" for None or NaN."""
    scaled = [math.nan if v is None else v * scale for v in values]
    decimals = _decimals(scaled)
    return [
        "n/a" if not math.isfinite(v) else f"{v:.{decimals}f}".replace("-", MINUS) for v in scaled
    ]


def format_p(p: float | None) -> str:
    """A p-value: "3e-9" below 0.001, else two significant digits ("0.041", "1")."""
    if p is None:
        return "n/a"
    if p == 0.0:
        return "0"
    if p < 1e-3:
        mantissa, exponent = f"{p:.0e}".split("e")
        return f"{mantissa}e{int(exponent)}"
    return f"{p:.2g}"


def format_level(value: float) -> str:
    """A factor level: "2" for whole numbers, else up to 6 significant digits."""
    return str(int(value)) if float(value).is_integer() else f"{value:.6g}"


def levels_text(levels: Mapping[str, float]) -> str:
    """ "link.delay_steps = 2, plant.mass_scale = 1.2" (empty without grid factors)."""
    return ", ".join(f"{name} = {format_level(value)}" for name, value in levels.items())


def _where(scenario: str, levels: Mapping[str, float]) -> str:
    return f"{scenario} ({levels_text(levels)})" if levels else scenario


def estimate_text(value: float | None, interval: Sequence[float] | None, metric: str) -> str:
    """ "−4.1 mm [−5.0, −3.2]": a value and its CI in the metric's display unit."""
    scale, unit = display_unit(metric)
    low, high = interval if interval is not None else (None, None)
    shown, shown_low, shown_high = format_numbers([value, low, high], scale)
    unit_text = f" {unit}" if unit else ""
    ci = f" [{shown_low}, {shown_high}]" if interval is not None else " [CI n/a]"
    return f"{shown}{unit_text}{ci}"


def paired_sentence(record: Mapping[str, Any]) -> str:
    """A paired-test record in words, e.g. "parallel beats mpc on figure8 rmse_m: median
    −4.1 mm [−5.0, −3.2], p_holm 3e-9, n = 50" (the median is winner − loser), or "no
    significant difference between ..." when p_holm >= SIGNIFICANCE."""
    a, b, metric = record["a"], record["b"], record["metric"]
    where = _where(record["scenario"], record.get("levels") or {})
    if not record["n"] or record["median_diff"] is None:
        return f"{a} and {b} on {where} {metric}: not compared (no sample finite for both)"
    diff, interval = record["median_diff"], record["ci95"]
    tail = f"p_holm {format_p(record['p_holm'])}, n = {record['n']}"
    if record["p_holm"] is None or record["p_holm"] >= SIGNIFICANCE:
        estimate = estimate_text(diff, interval, metric)
        return (
            f"no significant difference between {a} and {b} on {where} {metric}: "
            f"median {estimate}, {tail}"
        )
    if diff == 0.0:
        estimate = estimate_text(diff, interval, metric)
        return f"{a} and {b} differ on {where} {metric} (signed ranks): median {estimate}, {tail}"
    if diff > 0.0:  # say it from b's side: b − a < 0
        a, b = b, a
        diff = -diff
        interval = None if interval is None else (-interval[1], -interval[0])
    estimate = estimate_text(diff, interval, metric)
    verb = f"has a lower {metric} than" if metric in NO_DIRECTION else "beats"
    subject = f"on {where}" if metric in NO_DIRECTION else f"on {where} {metric}"
    return f"{a} {verb} {b} {subject}: median {estimate}, {tail}"


# ---------------------------------------------------------------- sections


def _spec(campaign: Mapping[str, Any]) -> Mapping[str, Any]:
    return campaign.get("campaign") or {}


def factor_text(factor: Mapping[str, Any]) -> str:
    """ "uniform [0.8, 1.2], relative" and the like."""
    kind, params = factor.get("kind"), list(factor.get("params") or [])
    if kind == "normal" and len(params) == 2:
        text = f"normal (mean {params[0]:g}, std {params[1]:g})"
    elif kind == "values":
        text = "grid levels " + ", ".join(format_level(float(p)) for p in params)
    else:
        text = f"{kind} [{', '.join(f'{p:g}' for p in params)}]"
    return text + (", relative (multiplies the scenario's value)" if factor.get("relative") else "")


def flown_section(
    campaign: Mapping[str, Any], columns: Mapping[str, np.ndarray], stats: Mapping[str, Any]
) -> list[Block]:
    """What was flown: the spec, the factors, flights by status and the flights that did not
    complete, with their messages."""
    spec = _spec(campaign)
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
    chosen = (
        (columns["scenario"] == scenario)
        & (columns["controller"] == controller)
        & (columns["status"] == status)
    )
    return int(np.count_nonzero(chosen))


def _not_completed(columns: Mapping[str, np.ndarray], grid_factors: Sequence[str]) -> list[Block]:
    rows = np.flatnonzero(columns["status"] != "completed")
    if len(rows) == 0:
        return [Paragraph("Every flight completed.")]
    messages = columns.get("message", np.full(len(columns["status"]), "", dtype=object))
    items = []
    for row in rows[:MAX_LISTED]:
        levels = {name: float(columns[name][row]) for name in grid_factors}
        where = f" ({levels_text(levels)})" if levels else ""
        items.append(
            f"{columns['scenario'][row]} / {columns['controller'][row]}, sample "
            f"{int(columns['sample'][row])}{where}: {columns['status'][row]}: {messages[row]}"
        )
    if len(rows) > MAX_LISTED:
        items.append(f"… and {len(rows) - MAX_LISTED} more (see {FLIGHTS_TABLE})")
    return [Heading(3, "Flights that did not complete"), Bullets(items)]


def _shown_metrics(stats: Mapping[str, Any], metrics: Sequence[str]) -> list[str]:
    """The metrics with at least one finite value in some group."""
    return [
        m for m in metrics if any(group["metrics"].get(m, {}).get("n") for group in stats["groups"])
    ]


def _group_header(stats: Mapping[str, Any]) -> list[str]:
    return (
        ["scenario", "levels", "controller"]
        if stats["grid_factors"]
        else ["scenario", "controller"]
    )


def _group_label(group: Mapping[str, Any]) -> list[str]:
    if not group["levels"]:
        return [group["scenario"], group["controller"]]
    return [group["scenario"], levels_text(group["levels"]), group["controller"]]


def _unit_label(metric: str) -> str:
    unit = display_unit(metric)[1]
    return f"{metric} [{unit}]" if unit else metric


def summary_section(stats: Mapping[str, Any]) -> list[Block]:
    """Per metric a table of the groups: n, failed, median and mean with their 95 % CIs, p5–p95;
    then the medians of the timing metrics."""
    blocks: list[Block] = [
        Heading(2, "Summary"),
        Paragraph(
            "Per scenario, grid level and controller: n finite values (missing: NaN, e.g. a "
            "failed flight), median and mean with bootstrap 95 % CIs (percentile method, "
            f"{stats['bootstrap']['n_resamples']} resamples), and the 5th–95th percentiles."
        ),
    ]
    for metric in _shown_metrics(stats, REPORT_METRICS):
        scale = display_unit(metric)[0]
        rows = []
        for group in stats["groups"]:
            s = group["metrics"][metric]
            spread = format_numbers([s["p5"], s["p95"]], scale)
            rows.append(
                [
                    *_group_label(group),
                    str(s["n"]),
                    str(s["n_missing"]),
                    estimate_text(s["median"], s["median_ci95"], metric),
                    estimate_text(s["mean"], s["mean_ci95"], metric),
                    f"{spread[0]} – {spread[1]}",
                ]
            )
        header = [*_group_header(stats), "n", "missing", "median", "mean", "p5 – p95"]
        blocks += [Heading(3, _unit_label(metric)), Table(header, rows)]
    timing = _shown_metrics(stats, TIMING_METRICS)
    if timing:
        rows = [
            [*_group_label(g), *(format_numbers([g["metrics"][m]["median"]])[0] for m in timing)]
            for g in stats["groups"]
        ]
        blocks += [
            Heading(3, "Timing (wall clock, medians; never pair-tested)"),
            Table([*_group_header(stats), *map(_unit_label, timing)], rows),
        ]
    return blocks


def completed_top(
    columns: Mapping[str, np.ndarray], chosen: np.ndarray, metric: str, scale: float
) -> float | None:
    """The top of a panel's value axis: a little above the largest finite value (× scale) of a
    completed flight among the chosen rows, so that a diverged flight does not squash the rest;
    None (no cut) without such a value."""
    values = np.asarray(columns[metric], dtype=float)[chosen & (columns["status"] == "completed")]
    values = values[np.isfinite(values)] * scale
    if len(values) == 0 or np.max(values) <= 0.0:
        return None
    return float(np.max(values)) * AXIS_HEADROOM


def distribution_section(
    columns: Mapping[str, np.ndarray], stats: Mapping[str, Any]
) -> list[Block]:
    """A box plot per main metric: one panel per scenario, a box per controller."""
    blocks: list[Block] = [Heading(2, "Distributions")]
    pooled = " (all grid levels pooled)" if stats["grid_factors"] else ""
    for metric in _shown_metrics(stats, REPORT_METRICS):
        scale = display_unit(metric)[0]
        panels = []
        for scenario in stats["scenarios"]:
            series = []
            for controller in stats["controllers"]:
                chosen = (columns["scenario"] == scenario) & (columns["controller"] == controller)
                values = np.asarray(columns[metric], dtype=float)[chosen]
                series.append(Series(controller, values[np.isfinite(values)] * scale))
            top = completed_top(columns, columns["scenario"] == scenario, metric, scale)
            panels.append(Panel(scenario, series, top))
        label = _unit_label(metric)
        png = box_plot(f"{label} per controller{pooled}", label, panels)
        blocks.append(Figure(f"box_{metric}", png, f"{label}: every finite flight{pooled}."))
    return blocks


def _diverges_text(stats: Mapping[str, Any], factor: str) -> list[list[str]]:
    rows = []
    for record in stats["diverges_at"]:
        if record["factor"] != factor:
            continue
        text = (
            f"diverges at {format_level(record['level'])} ({record['diverged']} diverged)"
            if record["level"] is not None
            else f"none up to {format_level(record['max_level'])}"
        )
        rows.append([record["scenario"], record["controller"], text])
    return rows


def _level_series(
    columns: Mapping[str, np.ndarray], chosen: np.ndarray, factor: str, metric: str, scale: float
) -> tuple[np.ndarray, ...]:
    level_column = np.asarray(columns[factor], dtype=float)
    values = np.asarray(columns[metric], dtype=float) * scale
    levels = np.unique(level_column[chosen & np.isfinite(level_column)])
    medians, lows, highs = [], [], []
    for level in levels:
        at = values[chosen & (level_column == level)]
        at = at[np.isfinite(at)]
        interval = bootstrap_ci(at, np.median) or (math.nan, math.nan)
        medians.append(float(np.median(at)) if len(at) else math.nan)
        lows.append(interval[0])
        highs.append(interval[1])
    return levels, np.asarray(medians), np.asarray(lows), np.asarray(highs)


def factor_section(
    columns: Mapping[str, np.ndarray], campaign: Mapping[str, Any], stats: Mapping[str, Any]
) -> list[Block]:
    """Each factor against FACTOR_METRICS, a panel per scenario: for a grid factor the median
    per level and its 95 % CI per controller, with where each first diverged; for a drawn factor
    the flights and the median in quantile bins of the factor with its 95 % CI."""
    factors = [f for f in _spec(campaign).get("factors") or [] if f["key"] in columns]
    if not factors:
        return []
    blocks: list[Block] = [Heading(2, "Factors")]
    diverged_at = {
        (r["factor"], r["scenario"], r["controller"]): r["level"] for r in stats["diverges_at"]
    }
    for factor in factors:
        key, grid = factor["key"], factor.get("kind") == "values"
        blocks += [Heading(3, key), Paragraph(f"{key}: {factor_text(factor)}.")]
        x_all = np.asarray(columns[key], dtype=float)
        for metric in _shown_metrics(stats, FACTOR_METRICS):
            scale = display_unit(metric)[0]
            panels = []
            for scenario in stats["scenarios"]:
                series = []
                for controller in stats["controllers"]:
                    chosen = (columns["scenario"] == scenario) & (
                        columns["controller"] == controller
                    )
                    y = np.asarray(columns[metric], dtype=float)[chosen] * scale
                    if grid:
                        centres, medians, lows, highs = _level_series(
                            columns, chosen, key, metric, scale
                        )
                        marker = diverged_at.get((key, scenario, controller))
                    else:
                        centres, medians, lows, highs = binned_median_ci(
                            x_all[chosen], y, FACTOR_BINS
                        )
                        marker = None
                    series.append(
                        Series(controller, y, x_all[chosen], centres, medians, lows, highs, marker)
                    )
                top = completed_top(columns, columns["scenario"] == scenario, metric, scale)
                panels.append(Panel(scenario, series, top))
            label = _unit_label(metric)
            how = "median per level" if grid else f"median in {FACTOR_BINS} quantile bins"
            if len(stats["grid_factors"]) > grid:
                how += " (the other grid factors' levels pooled)"
            png = factor_plot(f"{label} against {key}", key, label, panels)
            caption = f"{label} against {key}: every flight, the {how} and its 95 % CI band" + (
                "; dashed: the smallest level with a diverged flight." if grid else "."
            )
            blocks.append(Figure(f"factor_{key}_{metric}", png, caption))
        if grid:
            blocks.append(
                Table(["scenario", "controller", "divergence"], _diverges_text(stats, key))
            )
    return blocks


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
    names = sobol["names"]
    for metric in REPORT_METRICS:
        records = [r for r in sobol["indices"] if r["metric"] == metric]
        if not records:
            continue
        header = _group_header(stats)
        header += [f"{name} {kind}" for name in names for kind in ("S1", "ST")]
        rows = [
            [*_group_label(r)]
            + [
                f"{r[kind][name]:.2f} ± {r[kind + '_conf'][name]:.2f}".replace("-", MINUS)
                for name in names
                for kind in ("S1", "ST")
            ]
            for r in records
        ]
        blocks += [Heading(3, metric), Table(header, rows)]
    skipped = [r for r in sobol["skipped"] if r["metric"] in REPORT_METRICS]
    if skipped:
        items = [
            f"{_where(r['scenario'], r['levels'])} / {r['controller']} {r['metric']}: {r['reason']}"
            for r in skipped[:MAX_LISTED]
        ]
        if len(skipped) > MAX_LISTED:
            items.append(f"… and {len(skipped) - MAX_LISTED} more (see stats.json)")
        blocks += [Heading(3, "Not computed"), Bullets(items)]
    return blocks


def report_blocks(
    columns: Mapping[str, np.ndarray], campaign: Mapping[str, Any], stats: Mapping[str, Any]
) -> list[Block]:
    """The whole report as blocks (module docstring), from the table's columns, campaign.json
    and stats.json."""
    spec = _spec(campaign)
    title = "Campaign report" + (f": {spec['description']}" if spec.get("description") else "")
    blocks: list[Block] = [Heading(1, title)]
    blocks += flown_section(campaign, columns, stats)
    if stats["flights"]["total"] == 0:
        return blocks
    blocks += paired_section(stats)
    blocks += distribution_section(columns, stats)
    blocks += factor_section(columns, campaign, stats)
    blocks += sobol_section(stats)
    blocks += summary_section(stats)
    return blocks


# ---------------------------------------------------------------- rendering


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def to_markdown(blocks: Sequence[Block]) -> str:
    """The blocks as Markdown; a figure links DIR/report_figures/<name>.png."""
    parts = []
    for block in blocks:
        if isinstance(block, Heading):
            parts.append(f"{'#' * block.level} {block.text}")
        elif isinstance(block, Paragraph):
            parts.append(block.text)
        elif isinstance(block, Bullets):
            parts.append("\n".join(f"- {item}" for item in block.items))
        elif isinstance(block, Table):
            lines = ["| " + " | ".join(map(_md_cell, block.header)) + " |"]
            lines.append("|" + "---|" * len(block.header))
            lines += ["| " + " | ".join(map(_md_cell, row)) + " |" for row in block.rows]
            parts.append("\n".join(lines))
        else:
            parts.append(f"![{block.caption}]({FIGURES_DIR}/{block.name}.png)\n\n*{block.caption}*")
    return "\n\n".join(parts) + "\n"


HTML_STYLE = """
body { font-family: sans-serif; margin: 0 auto; padding: 1em 2em; max-width: 1150px;
       color: #222; background: #fff; line-height: 1.4; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.6em; text-align: left; }
th { background: #eee; }
figure { margin: 1em 0; }
img { max-width: 100%; height: auto; }
figcaption { font-style: italic; color: #444; }
"""


def to_html(blocks: Sequence[Block]) -> str:
    """The blocks as one HTML page: figures embedded as data:image/png URIs, inline CSS, no
    script and no external resource."""
    title = next((b.text for b in blocks if isinstance(b, Heading)), "Campaign report")
    parts = []
    for block in blocks:
        if isinstance(block, Heading):
            parts.append(f"<h{block.level}>{html.escape(block.text)}</h{block.level}>")
        elif isinstance(block, Paragraph):
            parts.append(f"<p>{html.escape(block.text)}</p>")
        elif isinstance(block, Bullets):
            items = "".join(f"<li>{html.escape(item)}</li>" for item in block.items)
            parts.append(f"<ul>{items}</ul>")
        elif isinstance(block, Table):
            head = "".join(f"<th>{html.escape(cell)}</th>" for cell in block.header)
            body = "".join(
                "<tr>" + "".join(f"<td>{html.escape(cell)}</td>" for cell in row) + "</tr>"
                for row in block.rows
            )
            parts.append(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
        else:
            data = base64.b64encode(block.png).decode("ascii")
            caption = html.escape(block.caption)
            parts.append(
                f'<figure><img alt="{caption}" src="data:image/png;base64,{data}">'
                f"<figcaption>{caption}</figcaption></figure>"
            )
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{HTML_STYLE}</style>\n</head>\n<body>\n"
        + "\n".join(parts)
        + "\n</body>\n</html>\n"
    )


# ---------------------------------------------------------------- files


def current_stats(directory: Path) -> dict[str, Any]:
    """DIR/stats.json, written first (stats.write_stats) when missing or older than the flights
    table or campaign.json."""
    directory = Path(directory)
    path = directory / STATS_FILE
    sources = [directory / campaign_stats.CAMPAIGN_FILE, directory / FLIGHTS_TABLE]
    sources += list((directory / FLIGHTS_TABLE).glob("*")) if sources[1].is_dir() else []
    newest = max((p.stat().st_mtime for p in sources if p.exists()), default=0.0)
    if not path.exists() or path.stat().st_mtime < newest:
        campaign_stats.write_stats(directory)
    return json.loads(path.read_text("utf-8"))


def write_report(directory: Path) -> tuple[Path, Path]:
    """Render DIR/report.md (figures in DIR/report_figures/) and the self-contained
    DIR/report.html from the campaign folder's results, without flying; returns both paths."""
    directory = Path(directory)
    campaign = read_campaign(directory)
    columns = columns_of(read_flights(directory))
    blocks = report_blocks(columns, campaign, current_stats(directory))
    figures = directory / FIGURES_DIR
    for figure in (b for b in blocks if isinstance(b, Figure)):
        figures.mkdir(exist_ok=True)
        write_atomically(
            figures / f"{figure.name}.png", lambda tmp, f=figure: tmp.write_bytes(f.png)
        )
    markdown = write_atomically(
        directory / REPORT_MD, lambda tmp: tmp.write_text(to_markdown(blocks), "utf-8")
    )
    page = write_atomically(
        directory / REPORT_HTML, lambda tmp: tmp.write_text(to_html(blocks), "utf-8")
    )
    return markdown, page
