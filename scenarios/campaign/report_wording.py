"""How the campaign report says things: the metrics it shows, units, numbers and tests in words.

Lengths in mm, times in s (from the metric name's suffix); numbers with one shared count of
decimals and a true minus sign; a paired test as "parallel beats mpc on figure8 rmse_m: median
−4.1 mm [−5.0, −3.2], p_holm 3e-9, n = 50". Everything here reads stats.json records.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from quadcosim.registry import CATEGORICAL_FACTORS
from quadcosim.scenarios.campaign.paired_tests import SIGNIFICANCE

REPORT_METRICS = (
    "rmse_m",
    "max_error_m",
    "steady_state_error_m",
    "peak_deviation_m",
    "recovery_time_s",
    "rmse_settled_m",
)
"""The metrics the report shows (stats.json holds every one)."""
NO_DIRECTION = frozenset({"mpc_trigger_rate"})
"""Flight metrics for which neither lower nor higher is better; lower is better for the rest."""
MINUS = "\N{MINUS SIGN}"


def shown_metrics(stats: Mapping[str, Any], metrics: Sequence[str]) -> list[str]:
    """The metrics with at least one finite value in some group of stats.json."""
    return [
        m for m in metrics if any(group["metrics"].get(m, {}).get("n") for group in stats["groups"])
    ]


def display_unit(metric: str) -> tuple[float, str]:
    """Scale and unit a metric is shown in, from its name's suffix: _m in mm, _s in s, ms."""
    if metric.endswith("_m"):
        return 1000.0, "mm"
    if metric.endswith("_s"):
        return 1.0, "s"
    if "_ms" in metric:
        return 1.0, "ms"
    return 1.0, ""


def unit_label(metric: str) -> str:
    """ "rmse_m [mm]": the metric's name and its display unit."""
    unit = display_unit(metric)[1]
    return f"{metric} [{unit}]" if unit else metric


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


def level_text(key: str, value: float) -> str:
    """A grid level of factor `key`: a categorical one's name (registry.CATEGORICAL_FACTORS),
    else format_level."""
    names = CATEGORICAL_FACTORS.get(key)
    if names is not None and float(value).is_integer() and 0 <= value < len(names):
        return names[int(value)]
    return format_level(value)


def levels_text(levels: Mapping[str, float]) -> str:
    """ "link.delay_steps = 2, plant.mass_scale = 1.2" (empty without grid factors)."""
    return ", ".join(f"{name} = {level_text(name, value)}" for name, value in levels.items())


def where_text(scenario: str, levels: Mapping[str, float]) -> str:
    """ "figure8 (link.delay_steps = 2)", or the scenario alone without grid factors."""
    return f"{scenario} ({levels_text(levels)})" if levels else scenario


def group_header(stats: Mapping[str, Any]) -> list[str]:
    """The leading column names of a table with a row per group."""
    if stats["grid_factors"]:
        return ["scenario", "levels", "controller"]
    return ["scenario", "controller"]


def group_label(group: Mapping[str, Any]) -> list[str]:
    """A group's (or any record with scenario, levels, controller) leading cells."""
    if not group["levels"]:
        return [group["scenario"], group["controller"]]
    return [group["scenario"], levels_text(group["levels"]), group["controller"]]


def factor_text(factor: Mapping[str, Any]) -> str:
    """ "uniform [0.8, 1.2], relative" and the like, from a campaign.json factor."""
    kind, params = factor.get("kind"), list(factor.get("params") or [])
    if kind == "normal" and len(params) == 2:
        text = f"normal (mean {params[0]:g}, std {params[1]:g})"
    elif kind == "values":
        key = str(factor.get("key"))
        text = "grid levels " + ", ".join(level_text(key, float(p)) for p in params)
    else:
        text = f"{kind} [{', '.join(f'{p:g}' for p in params)}]"
    return text + (", relative (multiplies the scenario's value)" if factor.get("relative") else "")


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
    where = where_text(record["scenario"], record.get("levels") or {})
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
