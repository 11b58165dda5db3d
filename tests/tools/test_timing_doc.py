"""docs/timing.md shows what the calibration wrote (tools/timing_doc.py) and every figure."""

from __future__ import annotations

import copy
import importlib.util
import json
from pathlib import Path

from quadcosim.timing.cost_model import QP_KEYS, solver_keys
from quadcosim.timing.work import DAQP, KERNEL_NAMES

ROOT = Path(__file__).resolve().parents[2]


def _tool():
    spec = importlib.util.spec_from_file_location("timing_doc", ROOT / "tools" / "timing_doc.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_calibration_tables_are_rendered_from_the_results_file() -> None:
    tool = _tool()
    text, results = tool.DOC.read_text(), json.loads(tool.RESULTS.read_text())
    assert tool.render(text, results) == text, "run: python tools/timing_doc.py render"
    changed = copy.deepcopy(results)
    changed["paper"]["max_ms"] += 1.0
    assert tool.render(text, changed) != text  # a changed result shows


def test_the_daqp_tables_are_rendered_from_its_results_file() -> None:
    tool = _tool()
    text = tool.DOC.read_text()
    results, daqp = json.loads(tool.RESULTS.read_text()), json.loads(tool.DAQP_RESULTS.read_text())
    assert tool.render(text, results, daqp) == text, "run: python tools/timing_doc.py render"
    changed = copy.deepcopy(daqp)
    core = next(iter(changed["cores"].values()))
    core["daqp"]["worst_held_out_error"] += 0.01
    assert tool.render(text, results, changed) != text  # a changed result shows


def test_every_figure_of_a_target_file_is_documented() -> None:
    text = (ROOT / "docs" / "timing.md").read_text()
    for key in (*QP_KEYS, *solver_keys(DAQP)):
        assert f"| `{key}` |" in text, key
    for name in KERNEL_NAMES:
        assert f"\n{name} = 1.0" in text, name
