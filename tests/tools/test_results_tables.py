"""The results tables in README.md and docs/ are generated from the pinned results file."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tool():
    spec = importlib.util.spec_from_file_location("results_tool", ROOT / "tools" / "results.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_generated_table_matches_the_pin(tool) -> None:
    assert tool.stale_files() == [], "run: python tools/results.py render"


def test_render_replaces_only_between_the_markers(tool) -> None:
    text = "before\n<!-- results:rmse -->\n| typed | by hand |\n<!-- /results -->\nafter\n"
    rendered = tool.render(text, {"rmse": "| generated |"})
    assert rendered == "before\n<!-- results:rmse -->\n| generated |\n<!-- /results -->\nafter\n"


def test_a_pinned_number_reaches_the_table(tool) -> None:
    pin = tool.read_pin()
    pin["flights"]["figure8"]["parallel"]["rmse_m"] = 0.012345
    assert "0.0123 (0.047)" in tool.tables(pin)["rmse"]
