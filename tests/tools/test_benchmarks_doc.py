"""docs/benchmarks.md shows what the benchmarks wrote (tools/benchmarks.py)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tool():
    spec = importlib.util.spec_from_file_location("bench_doc", ROOT / "tools" / "benchmarks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_doc_matches_the_results(tool) -> None:
    text = tool.DOC.read_text(encoding="utf-8")
    assert tool.render(text) == text, "run: python tools/benchmarks.py render"


def test_a_section_is_rendered_from_its_results_file(tool, tmp_path) -> None:
    document = {
        "command": "python bench/x.py",
        "machine": {"cpus": 2, "platform": "Linux", "python": "3.11", "load_average": [1.0]},
        "tables": [{"title": "t", "columns": ["a", "b"], "rows": [[1, "2.0 s (1.9–2.2)"]]}],
        "goals": [{"what": "b", "target": "≤ 3", "measured": "2.0 s", "met": True}],
    }
    (tmp_path / "x.json").write_text(json.dumps(document), encoding="utf-8")
    text = "intro\n<!-- bench:x -->\ntyped by hand\n<!-- /bench -->\nend\n"
    rendered = tool.render(text, tmp_path)
    assert "typed by hand" not in rendered and "| 1 | 2.0 s (1.9–2.2) |" in rendered
    assert "| b | ≤ 3 | 2.0 s | met |" in rendered and rendered.endswith("<!-- /bench -->\nend\n")
