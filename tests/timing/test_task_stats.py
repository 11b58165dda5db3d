"""A flight's timing in the three numbers a campaign stores (task_stats.deployment_metrics)."""

from __future__ import annotations

import math

from quadcosim.timing.task_stats import DEPLOYMENT_METRICS, deployment_metrics, ideal_report


def _timing(*fractions: float) -> dict:
    tasks = {f"task{i}": {"miss_fraction": f} for i, f in enumerate(fractions)}
    return {
        "flight_computer": "stm32f405",
        "tasks": tasks,
        "command_response_ms": {"p50": 1.0, "p99": 30.5, "max": 79.0},
        "demand": 1.9,
    }


def test_ideal_is_zero_compute_time() -> None:
    assert deployment_metrics(ideal_report()) == dict.fromkeys(DEPLOYMENT_METRICS, 0.0)


def test_the_worst_task_the_commands_p99_and_the_demand() -> None:
    metrics = deployment_metrics(_timing(0.0, 0.113, math.nan))
    assert metrics == {
        "deadline_miss_fraction": 0.113,
        "command_response_ms_p99": 30.5,
        "cpu_demand": 1.9,
    }
    assert math.isnan(deployment_metrics(_timing(math.nan))["deadline_miss_fraction"])
