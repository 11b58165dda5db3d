"""The campaign report's sections of figures: metric distributions, and each factor against metrics.

A figure has a panel per scenario and a colour per controller (report_plots.py draws it). Values
are shown in the metric's display unit (mm, s); a panel's value axis ends a little above the
completed flights, and what lies above (diverged flights) is drawn on its top edge.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from quadcosim.scenarios.campaign.estimates import binned_median_ci, level_median_ci
from quadcosim.scenarios.campaign.report_document import Block, Figure, Heading, Paragraph, Table
from quadcosim.scenarios.campaign.report_plots import Panel, Series, box_plot, factor_plot
from quadcosim.scenarios.campaign.report_wording import (
    REPORT_METRICS,
    display_unit,
    factor_text,
    format_level,
    shown_metrics,
    unit_label,
)
from quadcosim.scenarios.campaign.row_groups import rows_of
from quadcosim.scenarios.flight.flight_record import COMPLETED

FACTOR_METRICS = ("rmse_m", "max_error_m")
"""The metrics drawn against each factor."""
FACTOR_BINS = 5
AXIS_HEADROOM = 1.08

SeriesOf = Callable[[str, str, np.ndarray], Series]
"""series_of(scenario, controller, rows): one controller's Series in one scenario's panel."""


def completed_top(
    columns: Mapping[str, np.ndarray], chosen: np.ndarray, metric: str, scale: float
) -> float | None:
    """The top of a panel's value axis: a little above the largest finite value (× scale) of a
    completed flight among the chosen rows, so that a diverged flight does not squash the rest;
    None (no cut) without such a value."""
    values = np.asarray(columns[metric], dtype=float)[chosen & (columns["status"] == COMPLETED)]
    values = values[np.isfinite(values)] * scale
    if len(values) == 0 or np.max(values) <= 0.0:
        return None
    return float(np.max(values)) * AXIS_HEADROOM


def _panels(
    columns: Mapping[str, np.ndarray], stats: Mapping[str, Any], metric: str, series_of: SeriesOf
) -> list[Panel]:
    """A panel per scenario with series_of() of each controller, cut at completed_top."""
    scale = display_unit(metric)[0]
    panels = []
    for scenario in stats["scenarios"]:
        series = [
            series_of(scenario, controller, rows_of(columns, scenario, controller))
            for controller in stats["controllers"]
        ]
        top = completed_top(columns, columns["scenario"] == scenario, metric, scale)
        panels.append(Panel(scenario, series, top))
    return panels


def _box_figure(columns: Mapping[str, np.ndarray], stats: Mapping[str, Any], metric: str) -> Figure:
    """`metric`'s finite flights per controller, a panel per scenario."""
    scale = display_unit(metric)[0]
    pooled = " (all grid levels pooled)" if stats["grid_factors"] else ""

    def finite_flights(_: str, controller: str, rows: np.ndarray) -> Series:
        values = np.asarray(columns[metric], dtype=float)[rows]
        return Series(controller, values[np.isfinite(values)] * scale)

    label = unit_label(metric)
    panels = _panels(columns, stats, metric, finite_flights)
    png = box_plot(f"{label} per controller{pooled}", label, panels)
    return Figure(f"box_{metric}", png, f"{label}: every finite flight{pooled}.")


def distribution_section(
    columns: Mapping[str, np.ndarray], stats: Mapping[str, Any]
) -> list[Block]:
    """A box plot per main metric: one panel per scenario, a box per controller."""
    metrics = shown_metrics(stats, REPORT_METRICS)
    return [Heading(2, "Distributions"), *(_box_figure(columns, stats, m) for m in metrics)]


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


def _factor_figure(
    columns: Mapping[str, np.ndarray],
    stats: Mapping[str, Any],
    factor: Mapping[str, Any],
    metric: str,
) -> Figure:
    """`metric` against a campaign.json factor: for a grid factor the median per level and where
    each controller first diverged, for a drawn one the median in quantile bins; 95 % CI bands."""
    key, grid = factor["key"], factor.get("kind") == "values"
    scale = display_unit(metric)[0]
    x_all = np.asarray(columns[key], dtype=float)
    diverged_at = {
        (r["scenario"], r["controller"]): r["level"]
        for r in stats["diverges_at"]
        if r["factor"] == key
    }

    def flights_and_medians(scenario: str, controller: str, rows: np.ndarray) -> Series:
        x, y = x_all[rows], np.asarray(columns[metric], dtype=float)[rows] * scale
        if grid:
            per_bin, marker = level_median_ci(x, y), diverged_at.get((scenario, controller))
        else:
            per_bin, marker = binned_median_ci(x, y, FACTOR_BINS), None
        return Series(controller, y, x, *per_bin, marker)

    label = unit_label(metric)
    how = "median per level" if grid else f"median in {FACTOR_BINS} quantile bins"
    if len(stats["grid_factors"]) > grid:
        how += " (the other grid factors' levels pooled)"
    panels = _panels(columns, stats, metric, flights_and_medians)
    png = factor_plot(f"{label} against {key}", key, label, panels)
    caption = f"{label} against {key}: every flight, the {how} and its 95 % CI band" + (
        "; dashed: the smallest level with a diverged flight." if grid else "."
    )
    return Figure(f"factor_{key}_{metric}", png, caption)


def factor_section(
    columns: Mapping[str, np.ndarray], campaign: Mapping[str, Any], stats: Mapping[str, Any]
) -> list[Block]:
    """Each factor against FACTOR_METRICS, a panel per scenario: for a grid factor the median
    per level and its 95 % CI per controller, with where each first diverged; for a drawn factor
    the flights and the median in quantile bins of the factor with its 95 % CI."""
    spec = campaign.get("campaign") or {}
    factors = [f for f in spec.get("factors") or [] if f["key"] in columns]
    if not factors:
        return []
    blocks: list[Block] = [Heading(2, "Factors")]
    metrics = shown_metrics(stats, FACTOR_METRICS)
    for factor in factors:
        key = factor["key"]
        blocks += [Heading(3, key), Paragraph(f"{key}: {factor_text(factor)}.")]
        blocks += [_factor_figure(columns, stats, factor, metric) for metric in metrics]
        if factor.get("kind") == "values":
            table = Table(["scenario", "controller", "divergence"], _diverges_text(stats, key))
            blocks.append(table)
    return blocks
