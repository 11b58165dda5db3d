"""docs/controllers.md shows the stored deployment statistics (tools/deployment_results.py)."""

from __future__ import annotations

import copy
import importlib.util
import json
from pathlib import Path

import pytest
from marked_blocks import render_blocks

from quadcosim.registry import ALL_CONTROLLER_NAMES, PAPER_SCENARIOS
from quadcosim.scenarios.campaign.spec import load_campaign

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tool():
    spec = importlib.util.spec_from_file_location(
        "deployment_results", ROOT / "tools" / "deployment_results.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def evidence(tool) -> dict:
    return json.loads(tool.STORED.read_text(encoding="utf-8"))


def test_the_doc_shows_the_stored_statistics(tool, evidence) -> None:
    text = tool.DOC.read_text(encoding="utf-8")
    assert render_blocks(text, tool.blocks(evidence), tool.BEGIN, tool.END) == text, (
        "run: python tools/deployment_results.py render"
    )
    changed = copy.deepcopy(evidence)
    changed["deployment"]["groups"][0]["rmse_m"][0] += 0.001
    assert (
        render_blocks(text, tool.blocks(changed), tool.BEGIN, tool.END) != text
    )  # a changed result shows


def test_the_stored_runs_are_the_shipped_campaigns_in_full(evidence) -> None:
    deployment, mpc = evidence["deployment"], evidence["mpc"]
    assert deployment["description"] == load_campaign("deployment").description
    assert mpc["description"] == load_campaign("deployment-mpc").description
    assert tuple(deployment["scenarios"]) == PAPER_SCENARIOS
    assert tuple(deployment["controllers"]) == ALL_CONTROLLER_NAMES
    assert deployment["flights"]["total"] == 4 * 7 * 3 * 20
    samples = load_campaign("deployment-mpc").samples
    assert samples >= 20  # issue 20's least
    assert mpc["flights"]["total"] == 2 * 5 * 3 * samples
    assert all(g["n"] == 20 for g in deployment["groups"])
    assert all(g["n"] == samples for g in mpc["groups"])


@pytest.mark.parametrize(
    ("diff", "p_holm", "expected"),
    [(-1.0, 0.01, "better"), (1.0, 0.01, "worse"), (-1.0, 0.2, "no difference"),
     (None, None, "not compared")],
)  # fmt: skip
def test_a_verdict_reads_sign_and_significance(tool, diff, p_holm, expected) -> None:
    assert tool.verdict({"median_diff": diff, "p_holm": p_holm}) == expected
