"""The paper's reported numbers (§3) as data, and the project's goals checked against a comparison.

Every value is keyed by (scenario, controller, metric) with our metric names (docs/metrics.md),
so that a measured run and the paper's number for it meet on the same key. Rates are fractions
(0.387 = 38.7 %), like `mpc_trigger_rate`. Where the paper gives a number without naming a
scenario (§3.3, computation), it is filed under the nominal figure-8. Derived quantities the
paper states are kept as stated (they agree with the raw numbers to the last digit):

    degradation_pct                 (rmse_m mismatch − rmse_m figure8) / rmse_m figure8 · 100
    parallel_rmse_reduction_pct     (rmse_m of the controller − rmse_m of parallel)
                                    / rmse_m of the controller · 100, on figure8
    parallel_compute_reduction_pct  the same with controller_ms_per_step (paper: vs MPC)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

MetricsLookup = Mapping[tuple[str, str], Mapping[str, float]]
"""(scenario, controller) -> that flight's metrics (METRIC_NAMES, plus derived ones)."""

CONTROLLERS = ("pid", "mpc", "cascade", "parallel")
PROPOSED = "parallel"


@dataclass(frozen=True)
class PaperValue:
    """One number the paper reports: where (scenario, controller), what (metric), and its §."""

    scenario: str
    controller: str
    metric: str
    value: float
    section: str


def _per_controller(
    scenario: str, metric: str, values: tuple[float, ...], section: str
) -> tuple[PaperValue, ...]:
    return tuple(
        PaperValue(scenario, c, metric, v, section)
        for c, v in zip(CONTROLLERS, values, strict=True)
    )


PAPER_VALUES: tuple[PaperValue, ...] = (
    *_per_controller("figure8", "rmse_m", (0.215, 0.099, 0.080, 0.047), "3.1"),
    *_per_controller("figure8", "max_error_m", (0.487, 0.231, 0.168, 0.098), "3.1"),
    PaperValue("figure8", "parallel", "rmse_x_m", 0.039, "3.1"),
    PaperValue("figure8", "parallel", "rmse_y_m", 0.054, "3.1"),
    PaperValue("figure8", "parallel", "rmse_z_m", 0.033, "3.1"),
    PaperValue("figure8", "pid", "parallel_rmse_reduction_pct", 78.1, "3.1"),
    PaperValue("figure8", "mpc", "parallel_rmse_reduction_pct", 52.5, "3.1"),
    PaperValue("figure8", "cascade", "parallel_rmse_reduction_pct", 41.3, "3.1"),
    *_per_controller("pulse-wind", "peak_deviation_m", (0.312, 0.178, 0.215, 0.127), "3.2"),
    *_per_controller("pulse-wind", "recovery_time_s", (2.847, 1.523, 1.976, 0.826), "3.2"),
    *_per_controller(
        "continuous-wind", "steady_state_error_m", (0.089, 0.052, 0.058, 0.031), "3.2"
    ),
    *_per_controller("mismatch", "rmse_m", (0.298, 0.157, 0.119, 0.063), "3.2"),
    *_per_controller("mismatch", "degradation_pct", (38.6, 58.6, 48.8, 34.0), "3.2"),
    PaperValue("figure8", "parallel", "mpc_trigger_rate", 0.387, "3.3"),
    PaperValue("figure8", "parallel", "mpc_solve_ms_mean", 2.134, "3.3"),
    PaperValue("figure8", "parallel", "mpc_solve_ms_max", 4.567, "3.3"),
    PaperValue("figure8", "parallel", "controller_ms_per_step", 0.826, "3.3"),
    PaperValue("figure8", "mpc", "controller_ms_per_step", 2.089, "3.3"),
    PaperValue("figure8", "cascade", "controller_ms_per_step", 2.312, "3.3"),
    PaperValue("figure8", "mpc", "parallel_compute_reduction_pct", 60.5, "3.3"),
)


def paper_value(scenario: str, controller: str, metric: str) -> float | None:
    """The paper's number for this key, or None where the paper gives none."""
    for entry in PAPER_VALUES:
        if (entry.scenario, entry.controller, entry.metric) == (scenario, controller, metric):
            return entry.value
    return None


def paper_document() -> dict[str, dict[str, dict[str, float]]]:
    """The paper's numbers nested as {scenario: {controller: {metric: value}}} (for JSON)."""
    nested: dict[str, dict[str, dict[str, float]]] = {}
    for entry in PAPER_VALUES:
        nested.setdefault(entry.scenario, {}).setdefault(entry.controller, {})[entry.metric] = (
            entry.value
        )
    return nested


def relative_change_pct(value: float, base: float) -> float:
    """(value − base) / base · 100 (NaN when either is NaN or base is 0)."""
    if not (math.isfinite(value) and math.isfinite(base)) or base == 0.0:
        return math.nan
    return (value - base) / base * 100.0


def degradation_pct(metrics: MetricsLookup, controller: str) -> float:
    """Mismatch degradation of `controller`'s composite RMSE [%] (NaN if a flight is missing)."""
    nominal, mismatch = metrics.get(("figure8", controller)), metrics.get(("mismatch", controller))
    if nominal is None or mismatch is None:
        return math.nan
    return relative_change_pct(mismatch["rmse_m"], nominal["rmse_m"])


def reduction_pct(metrics: MetricsLookup, scenario: str, controller: str, metric: str) -> float:
    """How much lower parallel's `metric` is than `controller`'s on `scenario` [%]."""
    ours, theirs = metrics.get((scenario, PROPOSED)), metrics.get((scenario, controller))
    if ours is None or theirs is None:
        return math.nan
    return -relative_change_pct(ours[metric], theirs[metric])


@dataclass(frozen=True)
class Goal:
    """A target for the proposed controller: `metric` on `scenario` at most `limit`."""

    text: str
    scenario: str
    metric: str
    limit: float


@dataclass(frozen=True)
class GoalOutcome:
    """Whether a goal is met (None: not evaluated, a flight is missing) and what was measured."""

    text: str
    target: str
    met: bool | None
    measured: str


GOALS: tuple[Goal, ...] = (
    Goal("parallel composite RMSE, nominal figure-8", "figure8", "rmse_m", 0.047),
    Goal("parallel composite RMSE, model mismatch", "mismatch", "rmse_m", 0.063),
    Goal("parallel recovery time after the pulse", "pulse-wind", "recovery_time_s", 0.826),
    Goal(
        "parallel steady-state error, continuous wind",
        "continuous-wind",
        "steady_state_error_m",
        0.031,
    ),
    Goal("parallel MPC trigger rate, nominal figure-8", "figure8", "mpc_trigger_rate", 0.40),
)
BEST_GOAL_TEXT = "parallel has the lowest composite RMSE of the four on every paper scenario"


def recovered_never(metrics: Mapping[str, float]) -> bool:
    """Whether a pulse came and the altitude error was still outside the band at the end
    (recovery_time_s NaN with a finite peak), as opposed to no pulse within the flight."""
    return math.isnan(metrics.get("recovery_time_s", math.nan)) and math.isfinite(
        metrics.get("peak_deviation_m", math.nan)
    )


def format_goal_value(metric: str, value: float) -> str:
    """A goal's number with its unit: percent for rates, else 4 decimals."""
    if not math.isfinite(value):
        return "n/a"
    if metric == "mpc_trigger_rate":
        return f"{100.0 * value:.1f} %"
    return f"{value:.4f} {'s' if metric.endswith('_s') else 'm'}"


def evaluate_goal(goal: Goal, metrics: MetricsLookup) -> GoalOutcome:
    """Met iff the measured value is finite and <= the limit (no rounding in our favour)."""
    target = f"≤ {format_goal_value(goal.metric, goal.limit)}"
    run = metrics.get((goal.scenario, PROPOSED))
    if run is None:
        return GoalOutcome(
            goal.text, target, None, f"no completed flight {goal.scenario}/{PROPOSED}"
        )
    value = run[goal.metric]
    met = math.isfinite(value) and value <= goal.limit
    measured = format_goal_value(goal.metric, value)
    if goal.metric == "recovery_time_s" and math.isnan(value):
        measured = (
            "never recovered within the flight"
            if recovered_never(run)
            else "n/a (the flight ends before the pulse)"
        )
    return GoalOutcome(goal.text, target, met, measured)


def evaluate_best_goal(metrics: MetricsLookup, scenarios: tuple[str, ...]) -> GoalOutcome:
    """Parallel lowest rmse_m among the four controllers on each of `scenarios`."""
    target = "best on " + ", ".join(scenarios)
    losses, missing = [], []
    for scenario in scenarios:
        flown = {
            c: metrics[(scenario, c)]["rmse_m"] for c in CONTROLLERS if (scenario, c) in metrics
        }
        if len(flown) < len(CONTROLLERS):
            missing.append(scenario)
            continue
        best = min(flown, key=lambda c: (not math.isfinite(flown[c]), flown[c]))
        if best != PROPOSED:
            losses.append(
                f"{scenario}: {best} {flown[best]:.4f} m < parallel {flown[PROPOSED]:.4f} m"
            )
    if missing:
        return GoalOutcome(
            BEST_GOAL_TEXT,
            target,
            None,
            "no completed flights of all four controllers on " + ", ".join(missing),
        )
    if losses:
        return GoalOutcome(BEST_GOAL_TEXT, target, False, "; ".join(losses))
    return GoalOutcome(BEST_GOAL_TEXT, target, True, "best on all")


def evaluate_goals(metrics: MetricsLookup, scenarios: tuple[str, ...]) -> list[GoalOutcome]:
    """Every goal of GOALS, then the 'best on every scenario' goal over `scenarios`."""
    return [
        *(evaluate_goal(goal, metrics) for goal in GOALS),
        evaluate_best_goal(metrics, scenarios),
    ]


def verdict(outcome: GoalOutcome) -> str:
    """ "met", "not reached" or "not evaluated"."""
    return {True: "met", False: "not reached", None: "not evaluated"}[outcome.met]


@dataclass(frozen=True)
class Column:
    """A table column: our `metric` on `scenario`, with the paper's number beside it if any."""

    header: str
    scenario: str
    metric: str


@dataclass(frozen=True)
class TableSpec:
    """One of summary.md's tables: a row per controller, these columns."""

    title: str
    columns: tuple[Column, ...]
    note: str = ""


def _columns(scenario: str, *pairs: tuple[str, str]) -> tuple[Column, ...]:
    return tuple(Column(header, scenario, metric) for header, metric in pairs)


TABLES: tuple[TableSpec, ...] = (
    TableSpec(
        "Tracking: nominal figure-8 (paper §3.1, Fig. 3)",
        _columns(
            "figure8",
            ("RMSE x [m]", "rmse_x_m"),
            ("RMSE y [m]", "rmse_y_m"),
            ("RMSE z [m]", "rmse_z_m"),
            ("composite RMSE [m]", "rmse_m"),
            ("max error [m]", "max_error_m"),
            ("settled RMSE, t ≥ 2 s [m]", "rmse_settled_m"),
        ),
        "Settled RMSE is ours only: the vehicle starts at rest on a moving reference.",
    ),
    TableSpec(
        "Pulse wind: [3.0, 2.0, 1.5] N on [8.0, 8.5) s (paper §3.2, Fig. 4)",
        _columns(
            "pulse-wind",
            ("peak altitude deviation [m]", "peak_deviation_m"),
            ("recovery time [s]", "recovery_time_s"),
            ("composite RMSE [m]", "rmse_m"),
        ),
        "Recovery: back within 0.02 m of z_ref for good, from the onset; 0 = the error "
        "never left the band; 'never' = still outside at the end of the flight.",
    ),
    TableSpec(
        "Continuous wind: Dryden 0.5 N RMS + [0.8, 0.6, 0.0] N bias (paper §3.2)",
        _columns(
            "continuous-wind",
            ("steady-state error, last 5 s [m]", "steady_state_error_m"),
            ("composite RMSE [m]", "rmse_m"),
        ),
    ),
    TableSpec(
        "Model mismatch: plant mass +20 %, inertia +15 % (paper §3.2)",
        (
            Column("nominal RMSE [m]", "figure8", "rmse_m"),
            Column("mismatch RMSE [m]", "mismatch", "rmse_m"),
            Column("degradation [%]", "mismatch", "degradation_pct"),
        ),
        "Degradation = (RMSE mismatch − RMSE nominal) / RMSE nominal · 100.",
    ),
    TableSpec(
        "Computation: nominal figure-8 (paper §3.3, Fig. 5)",
        _columns(
            "figure8",
            ("MPC trigger rate", "mpc_trigger_rate"),
            ("solve mean [ms]", "mpc_solve_ms_mean"),
            ("solve max [ms]", "mpc_solve_ms_max"),
            ("controller per step [ms]", "controller_ms_per_step"),
            ("real-time factor", "realtime_factor"),
        ),
        "Times are this machine's (see Machine); the paper's are MATLAB/Simulink on its own.",
    ),
)
"""The paper's tables in summary.md, in order."""

EVERY_SCENARIO_TABLES = (
    ("Composite RMSE [m] on every scenario", "rmse_m"),
    ("MPC trigger rate on every scenario", "mpc_trigger_rate"),
)
"""(title, metric) of the tables with one column per scenario flown."""


def every_scenario_table(title: str, metric: str, scenarios: tuple[str, ...]) -> TableSpec:
    """A table of `metric` with one column per scenario."""
    return TableSpec(title, tuple(Column(s, s, metric) for s in scenarios))
