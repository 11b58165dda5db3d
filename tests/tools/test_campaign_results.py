"""docs/controllers.md shows the stored paper Monte Carlo statistics (tools/campaign_results.py)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from quadcosim.registry import ALL_CONTROLLER_NAMES, PAPER_SCENARIOS

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tool():
    spec = importlib.util.spec_from_file_location(
        "campaign_results", ROOT / "tools" / "campaign_results.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_doc_matches_the_stored_statistics(tool) -> None:
    assert tool.main(["check"]) == 0, "run: python tools/campaign_results.py render"


def test_the_stored_run_is_the_shipped_campaign_in_full(tool) -> None:
    stats = json.loads(tool.STORED.read_text(encoding="utf-8"))
    assert tuple(stats["scenarios"]) == PAPER_SCENARIOS
    assert tuple(stats["controllers"]) == ALL_CONTROLLER_NAMES
    assert stats["flights"]["total"] == 4 * 7 * 50
    assert stats["flights"]["failed"] == 0
    assert all(g["flights"] == 50 for g in stats["groups"])


@pytest.mark.parametrize(
    ("diff", "p_holm", "expected"),
    [
        (-1.0, 0.01, "better"),
        (1.0, 0.01, "worse"),
        (-1.0, 0.2, "no difference"),
        (0.0, 0.01, "no difference"),
        (None, None, "not compared"),
    ],  # fmt: skip
)
def test_a_verdict_reads_sign_and_significance(tool, diff, p_holm, expected) -> None:
    assert tool.verdict({"median_diff": diff, "p_holm": p_holm}) == expected


def test_a_pair_stored_the_other_way_round_is_flipped(tool) -> None:
    record = {
        "scenario": "figure8",
        "metric": "rmse_m",
        "a": "mpc",
        "b": "parallel",
        "median_diff": -0.01,
        "ci95": [-0.02, -0.005],
        "p": 0.001,
        "p_holm": 0.002,
        "n": 50,
    }
    stats = {"paired": [record]}  # fmt: skip
    flipped = tool._pair(stats, "figure8", "rmse_m", "parallel", "mpc")
    assert flipped["median_diff"] == 0.01 and flipped["ci95"] == [0.005, 0.02]
    assert tool.verdict(flipped) == "worse"
