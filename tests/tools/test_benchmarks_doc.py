"""docs/benchmarks.md and README.md's times show what the benchmarks wrote (tools/benchmarks.py)."""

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


def test_the_readme_times_match_the_results(tool) -> None:
    text = tool.README.read_text(encoding="utf-8")
    rendered, problems = tool.render_times(text)
    assert not problems, "\n".join(problems)
    assert rendered == text, "run: python tools/benchmarks.py render"


def _machine(cpu_model: str = "AMD EPYC") -> dict:
    return {
        "cpu_model": cpu_model,
        "cpus": 2,
        "python_loop_s": 0.1261,
        "python_loop_command": 'python3 -m timeit "s = 0"',
        "load_average": [3.14, 2.0, 1.0],
    }


def _write(folder: Path, name: str, document: dict) -> None:
    (folder / f"{name}.json").write_text(json.dumps(document), encoding="utf-8")


def _fresh(cpu_model: str = "AMD EPYC") -> dict:
    times_s = {"pip-install": [70.2, 50.1, 59.4], "compare-first": [19.46], "compare-again": [4.84]}
    return {"machine": _machine(cpu_model), "times_s": times_s}


README_TEXT = (
    "on <!-- bench-time:machine -->?<!-- /bench-time -->: "
    "<!-- bench-time:pip-install -->?<!-- /bench-time -->, "
    "<!-- bench-time:compare-first-run -->?<!-- /bench-time -->, "
    "<!-- bench-time:compare-warm -->?<!-- /bench-time -->, "
    "<!-- bench-time:suite -->?<!-- /bench-time -->; "
    "<!-- bench-time:yardstick -->?<!-- /bench-time -->"
)


def test_the_readme_times_are_the_medians_of_the_results(tool, tmp_path) -> None:
    _write(tmp_path, "startup_fresh", _fresh())
    _write(tmp_path, "suite_time", {"machine": _machine(), "wall_s": [372.0, 400.0, 300.0]})
    rendered, problems = tool.render_times(README_TEXT, tmp_path)
    assert not problems
    assert "?" not in rendered
    assert (
        "AMD EPYC, 2 cores, 3-million-iteration Python loop 0.13 s, load average 3.1<!--"
        in rendered
    )
    assert "-->59 s<!--" in rendered and "-->19 s<!--" in rendered and "-->4.8 s<!--" in rendered
    assert "-->6.2 minutes<!--" in rendered and '-->`python3 -m timeit "s = 0"`<!--' in rendered


def test_a_missing_results_file_keeps_its_times_and_says_what_to_run(tool, tmp_path) -> None:
    _write(tmp_path, "startup_fresh", _fresh())
    rendered, problems = tool.render_times(README_TEXT, tmp_path)
    assert "<!-- bench-time:suite -->?<!-- /bench-time -->" in rendered
    assert "-->4.8 s<!--" in rendered
    assert len(problems) == 1 and "suite_time.json: run python bench/suite_time.py" in problems[0]


def test_times_from_two_machines_are_refused(tool, tmp_path) -> None:
    _write(tmp_path, "startup_fresh", _fresh())
    _write(tmp_path, "suite_time", {"machine": _machine("Intel Xeon"), "wall_s": [372.0]})
    _, problems = tool.render_times(README_TEXT, tmp_path)
    assert len(problems) == 1 and "Intel Xeon" in problems[0] and "AMD EPYC" in problems[0]


def test_times_from_one_cpu_model_at_another_speed_are_refused(tool, tmp_path) -> None:
    _write(tmp_path, "startup_fresh", _fresh())
    slower = {**_machine(), "python_loop_s": 0.1261 * 1.3}
    _write(tmp_path, "suite_time", {"machine": slower, "wall_s": [372.0]})
    _, problems = tool.render_times(README_TEXT, tmp_path)
    assert len(problems) == 1 and "0.13 s" in problems[0] and "0.16 s" in problems[0]
    _write(
        tmp_path, "suite_time", {"machine": {**_machine(), "python_loop_s": 0.15}, "wall_s": [1]}
    )
    assert tool.render_times(README_TEXT, tmp_path)[1] == []


def test_an_unknown_readme_time_is_named(tool, tmp_path) -> None:
    _write(tmp_path, "startup_fresh", _fresh())
    _write(tmp_path, "suite_time", {"machine": _machine(), "wall_s": [372.0]})
    text = "<!-- bench-time:compare-cold -->5 s<!-- /bench-time -->"
    rendered, problems = tool.render_times(text, tmp_path)
    assert rendered == text and len(problems) == 1 and "bench-time:compare-cold" in problems[0]
