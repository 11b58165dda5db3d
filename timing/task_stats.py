"""What each task did over a flight: activations, skips, deadline misses, response and
execution times, CPU utilisation, and the warnings a user must see (docs/scheduling.md,
"What a flight reports")."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quadcosim.registry import IDEAL_FLIGHT_COMPUTER
from quadcosim.timing.scheduler import Job
from quadcosim.timing.tasks import Task
from quadcosim.units import NS_PER_MS

PERCENTILES = (("p50", 50.0), ("p99", 99.0))
MISS_WARNING_FRACTION = 0.0
"""A task that missed more than this fraction of its deadlines is named in the warnings."""


@dataclass
class TaskCounts:
    """One task's tally (times in ns); last_work and last_cost_ns: the work of its last
    activation and what it cost (a task's fixed work comes back as the same object).
    response_ns and cost_ns are arrays where the executive adopted a compiled flight's
    tallies (Executive.adopt)."""

    task: Task
    released: int = 0
    skipped: int = 0
    completed: int = 0
    late: int = 0
    preemptions: int = 0
    busy_ns: int = 0
    last_cost_ns: int = 0
    last_work: object = None
    response_ns: list[int] | np.ndarray = field(default_factory=list)
    cost_ns: list[int] | np.ndarray = field(default_factory=list)


def times_ms(values_ns: Sequence[int] | np.ndarray) -> dict[str, float]:
    """p50, p99 and max [ms] of times [ns] (NaN without any)."""
    if len(values_ns) == 0:
        return {**{name: math.nan for name, _ in PERCENTILES}, "max": math.nan}
    array = np.asarray(values_ns, dtype=float) / NS_PER_MS
    values = np.percentile(array, [q for _, q in PERCENTILES])  # one sort for both
    out = {name: float(value) for (name, _), value in zip(PERCENTILES, values, strict=True)}
    out["max"] = float(array.max())
    return out


def task_document(
    counts: TaskCounts, unfinished: list[Job], end_ns: int, duration_ns: int
) -> dict[str, Any]:
    """One task's block of result.json's timing (docs/scheduling.md): every count, the
    response and execution times [ms], the share of the core it took. `unfinished`: its jobs
    still running or queued at the flight's end `end_ns` (a miss once past their deadline)."""
    overdue = sum(1 for job in unfinished if job.deadline_ns < end_ns)
    activations = counts.released + counts.skipped
    misses = counts.late + counts.skipped + overdue
    costs = np.asarray(counts.cost_ns, dtype=float) / NS_PER_MS
    task = counts.task
    return {
        "period_ms": task.period_ns / NS_PER_MS,
        "priority": task.priority,
        "policy": task.policy,
        "writes_motors": task.decl.writes_motors,
        "activations": activations,
        "completed": counts.completed,
        "skipped": counts.skipped,
        "unfinished": len(unfinished),
        "deadline_misses": misses,
        "miss_fraction": misses / activations if activations else math.nan,
        "preemptions": counts.preemptions,
        "response_ms": times_ms(counts.response_ns),
        "execution_ms": {
            "mean": float(costs.mean()) if costs.size else math.nan,
            "max": float(costs.max()) if costs.size else math.nan,
        },
        "utilisation": counts.busy_ns / duration_ns if duration_ns else math.nan,
        "demand": _demand(costs, activations, duration_ns),
    }


def _demand(costs_ms: np.ndarray, activations: int, duration_ns: int) -> float:
    """The share of the core the task asks for: its mean execution time times its
    activations, skipped ones included, over the flight (> 1 summed: more than the core)."""
    if not costs_ms.size or not duration_ns:
        return math.nan
    return float(costs_ms.mean()) * NS_PER_MS * activations / duration_ns


def miss_warnings(tasks: dict[str, dict[str, Any]]) -> list[str]:
    """One line per task that missed deadlines: "mpc missed 63 % of its deadlines (1260 of
    2000; 40 skipped)"."""
    lines = []
    for name, block in tasks.items():
        fraction = block["miss_fraction"]
        if fraction > MISS_WARNING_FRACTION:
            percent = 100.0 * fraction
            shown = f"{percent:.0f}" if percent >= 1.0 else f"{percent:.2g}"
            lines.append(
                f"{name} missed {shown} % of its deadlines "
                f"({block['deadline_misses']} of {block['activations']}; "
                f"{block['skipped']} skipped)"
            )
    return lines


def demand_warning(demand: float) -> list[str]:
    """A line when the task set asks more of the core than it has (the flight still flies,
    its misses counted)."""
    if demand > 1.0:
        return [f"the tasks asked for {100.0 * demand:.0f} % of the core"]
    return []


def ideal_report() -> dict[str, Any]:
    """The timing block of a flight on `ideal`: zero compute time, no tasks modelled."""
    return {"flight_computer": IDEAL_FLIGHT_COMPUTER, "tasks": {}, "warnings": []}


def summary_lines(timing: dict[str, Any]) -> list[str]:
    """What a run's text says of its flight computer: nothing on ideal; else the target, the
    commands' response times, the core's load, each task's execution and response times, and
    every warning ("warning: mpc missed 63 % of its deadlines ...")."""
    if timing.get("flight_computer", IDEAL_FLIGHT_COMPUTER) == IDEAL_FLIGHT_COMPUTER:
        return []
    response = timing["command_response_ms"]
    lines = [
        f"on {timing['flight_computer']} (grid {timing['grid_s'] * 1e3:g} ms, MPC "
        f"{timing['mpc']}, overrun {timing['overrun']}): commands act {response['p50']:g} / "
        f"{response['p99']:g} / {response['max']:g} ms (p50 / p99 / max) after their "
        f"sample; the core {100.0 * timing['utilisation']:.1f} % busy"
    ]
    for name, block in timing["tasks"].items():
        execution, times = block["execution_ms"], block["response_ms"]
        lines.append(
            f"  {name:<9} every {block['period_ms']:g} ms: runs {execution['mean']:.3g} ms "
            f"(max {execution['max']:.3g}), responds {times['p50']:.3g} / {times['p99']:.3g} / "
            f"{times['max']:.3g} ms, {block['deadline_misses']} of {block['activations']} "
            "deadlines missed"
        )
    lines += [f"warning: {line}" for line in timing["warnings"]]
    return lines


DEPLOYMENT_METRICS = ("deadline_miss_fraction", "command_response_ms_p99", "cpu_demand")
"""A flight's timing in three numbers, the columns a campaign stores beside the metrics
(docs/campaigns.md): the largest miss_fraction of any task, the applied commands' p99
response time [ms] (sample to taking effect) and the share of the core the tasks asked for
(above 1: more than it has). All 0 on `ideal`; modelled, so the same on any machine."""


def deployment_metrics(timing: dict[str, Any]) -> dict[str, float]:
    """DEPLOYMENT_METRICS of a flight's timing block (result.json's `timing`)."""
    if timing.get("flight_computer", IDEAL_FLIGHT_COMPUTER) == IDEAL_FLIGHT_COMPUTER:
        return dict.fromkeys(DEPLOYMENT_METRICS, 0.0)
    fractions = [block["miss_fraction"] for block in timing["tasks"].values()]
    finite = [f for f in fractions if not math.isnan(f)]
    return {
        "deadline_miss_fraction": max(finite) if finite else math.nan,
        "command_response_ms_p99": float(timing["command_response_ms"]["p99"]),
        "cpu_demand": float(timing["demand"]),
    }
