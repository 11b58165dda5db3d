"""`quadcosim compare`: summary.json, summary.md beside the paper, figures, per-flight files."""

import json
import subprocess
import sys

import pytest

from quadcosim.scenarios import paper
from quadcosim.scenarios.compare import (
    FIGURE_FILES,
    Comparison,
    parse_names,
    run_compare,
    summary_markdown,
)
from quadcosim.scenarios.metrics import METRIC_NAMES
from quadcosim.scenarios.outputs import RESULT_KEYS

CONTROLLERS = ("pid", "mpc", "cascade", "parallel")
SCENARIOS = ("figure8", "pulse-wind", "continuous-wind", "mismatch")
TABLE_TITLES = (
    "## Goals",
    "## Tracking: nominal figure-8",
    "## Pulse wind",
    "## Continuous wind",
    "## Model mismatch",
    "## Computation",
    "## All flights",
    "## Machine",
)


def quadcosim(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "quadcosim.cli", *args], capture_output=True, text=True, timeout=300
    )


def test_full_comparison_at_one_second(tmp_path) -> None:
    done = quadcosim("compare", "--duration", "1", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    runs = summary["runs"]
    assert len(runs) == 16
    assert [(r["scenario"], r["controller"]) for r in runs] == [
        (s, c) for s in SCENARIOS for c in CONTROLLERS
    ]
    for run in runs:
        assert list(run) == list(RESULT_KEYS)
        assert list(run["metrics"]) == list(METRIC_NAMES)
        assert (run["status"], run["steps"], run["duration_s"]) == ("completed", 100, 1.0)
        own = json.loads(
            (tmp_path / "runs" / run["scenario"] / run["controller"] / "result.json").read_text(
                encoding="utf-8"
            )
        )
        assert own["metrics"]["rmse_m"] == run["metrics"]["rmse_m"]
        assert (tmp_path / "runs" / run["scenario"] / run["controller"] / "trajectory.csv").exists()
    assert summary["paper"]["figure8"]["parallel"]["rmse_m"] == 0.047
    assert summary["paper"]["pulse-wind"]["parallel"]["recovery_time_s"] == 0.826
    assert summary["duration_s"] == 1.0
    assert summary["machine"]["cpu_count"] >= 1
    assert len(summary["goals"]) == len(paper.GOALS) + 1
    markdown = (tmp_path / "summary.md").read_text(encoding="utf-8")
    for title in TABLE_TITLES:
        assert title in markdown
    for paper_number in ("0.047", "0.215", "0.826", "2.847", "0.031", "34.0 %", "38.7 %", "2.134"):
        assert paper_number in markdown
    assert "shortened to 1 s" in markdown
    for name in FIGURE_FILES.values():
        assert (tmp_path / name).read_bytes().startswith(b"\x89PNG")
    assert "flight 16/16" in done.stderr
    assert "Goals:" in done.stdout and "ours / paper" in done.stdout


def test_reduced_comparison_sees_the_pulse_and_reports_missing_goals(tmp_path) -> None:
    done = quadcosim(
        *"compare --duration 9 --controllers pid,parallel".split(),
        *"--scenarios pulse-wind,figure8 --out".split(),
        str(tmp_path),
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    assert [(r["scenario"], r["controller"]) for r in summary["runs"]] == [
        ("pulse-wind", "pid"),
        ("pulse-wind", "parallel"),
        ("figure8", "pid"),
        ("figure8", "parallel"),
    ]
    pulse = summary["runs"][1]["metrics"]
    assert pulse["peak_deviation_m"] > 0.0
    goals = {g["goal"]: g for g in summary["goals"]}
    assert goals[paper.BEST_GOAL_TEXT]["met"] is None
    assert goals["parallel composite RMSE, model mismatch"]["met"] is None
    markdown = (tmp_path / "summary.md").read_text(encoding="utf-8")
    assert "not evaluated" in markdown
    assert f"| {pulse['peak_deviation_m']:.4f} | 0.127 |" in markdown
    assert {p.name for p in tmp_path.glob("*.png")} == set(FIGURE_FILES.values())


def test_summary_tables_show_the_measured_numbers() -> None:
    comparison = run_compare(["figure8", "mismatch"], ["pid", "parallel"], duration_s=0.3)
    assert isinstance(comparison, Comparison) and len(comparison.runs) == 4
    markdown = summary_markdown(comparison, {"cpu": "test"})
    lookup = comparison.metrics_lookup()
    nominal, mismatch = lookup[("figure8", "parallel")], lookup[("mismatch", "parallel")]
    degradation = (mismatch["rmse_m"] - nominal["rmse_m"]) / nominal["rmse_m"] * 100.0
    assert mismatch["degradation_pct"] == pytest.approx(degradation)
    row = (
        f"| (D) parallel PID-MPC | {nominal['rmse_m']:.4f} | 0.047 | "
        f"{mismatch['rmse_m']:.4f} | 0.063 | {degradation:.1f} % | 34.0 % |"
    )
    assert row in markdown


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("pid,lqr", "unknown controller 'lqr'"),
        ("pid,pid", "twice"),
        ("pid,,mpc", "list"),
    ],
)
def test_parse_names_rejects_bad_lists(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_names(text, CONTROLLERS, "controllers")
