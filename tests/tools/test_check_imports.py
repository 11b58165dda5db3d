"""The import rules hold, and a wrong import breaks them (tools/check_imports.py)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tool():
    spec = importlib.util.spec_from_file_location(
        "check_imports", ROOT / "tools" / "check_imports.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _add_import(tree: Path, module: str, statement: str) -> None:
    path = tree.joinpath(*module.split(".")).with_suffix(".py")
    path.write_text(path.read_text(encoding="utf-8") + f"\n{statement}\n", encoding="utf-8")


def test_the_tree_keeps_every_contract(tool, tmp_path) -> None:
    done = tool.lint(tool.lay_out(tmp_path))
    assert done.returncode == 0, done.stdout + done.stderr
    assert "0 broken" in done.stdout


def test_no_module_reaches_itself_and_a_cycle_is_found(tool, tmp_path) -> None:
    tree = tool.lay_out(tmp_path)
    assert tool.import_cycles(tree) == []
    _add_import(
        tree,
        "quadcosim.scenarios.experiments.paper",
        "import quadcosim.scenarios.experiments.compare",
    )
    assert ("quadcosim.scenarios.experiments.compare", "quadcosim.scenarios.experiments.paper") in (
        tool.import_cycles(tree)
    )


@pytest.mark.parametrize(
    ("module", "statement", "contract"),
    [
        (
            "quadcosim.fmu.plant",
            "import quadcosim.controller.mixer",
            "The plant and the controllers know nothing of each other BROKEN",
        ),
        (
            "quadcosim.link.wire.codec",
            "import quadcosim.scenarios.experiments.run",
            "Layers: cli > scenarios",
        ),
        ("quadcosim.controller.mpc", "import quadcosim.link.wire.codec", "Layers: cli > scenarios"),
        ("quadcosim.contract", "import quadcosim.controller.mixer", "Layers: cli > scenarios"),
        (
            "quadcosim.scenarios.executor.landed",
            "import quadcosim.scenarios.campaign.rows",
            "Inside scenarios: experiments | campaign > executor | output > flight > spec",
        ),
        (
            "quadcosim.scenarios.flight.simulate",
            "import quadcosim.scenarios.executor.landed",
            "Inside scenarios: experiments | campaign > executor | output > flight > spec",
        ),
        (
            "quadcosim.scenarios.executor.spool",
            "import quadcosim.scenarios.output.outputs",
            "Inside scenarios: experiments | campaign > executor | output > flight > spec",
        ),
        (
            "quadcosim.scenarios.output.plots",
            "import quadcosim.scenarios.experiments.compare",
            "Inside scenarios: experiments | campaign > executor | output > flight > spec",
        ),
        (
            "quadcosim.scenarios.flight.simulate",
            "import quadcosim.scenarios.output.outputs",
            "Inside scenarios: experiments | campaign > executor | output > flight > spec",
        ),
        (
            "quadcosim.scenarios.campaign.sobol_indices",
            "import quadcosim.scenarios.campaign.stats_document",
            "Campaign analysis: runner > report",
        ),
    ],
)
def test_a_wrong_import_breaks_a_contract(tool, tmp_path, module, statement, contract) -> None:
    tree = tool.lay_out(tmp_path)
    _add_import(tree, module, statement)
    done = tool.lint(tree)
    assert done.returncode != 0
    assert contract in done.stdout
    assert "BROKEN" in done.stdout and module in done.stdout


def test_every_import_is_one_the_architecture_table_allows(tool, tmp_path) -> None:
    allowed = tool.allowed_imports(tool.ARCHITECTURE.read_text(encoding="utf-8"))
    assert set(allowed) == {"cli", *tool.PARTS, "base"}
    assert allowed["base"] == set() and allowed["fmu"] == {"base"}  # base: only itself
    tree = tool.lay_out(tmp_path)
    assert tool.table_crossings(tree) == []
    _add_import(tree, "quadcosim.timing.tasks", "import quadcosim.link.wire.udp")
    (crossing,) = tool.table_crossings(tree)
    assert crossing.startswith("quadcosim.timing.tasks -> quadcosim.link.wire.udp (timing may")


def test_a_layer_the_table_leaves_out_is_a_crossing(tool) -> None:
    """The table, not the contracts, is what is checked: without timing in the experiments'
    row, the scenarios' imports of timing/ cross it."""
    text = tool.ARCHITECTURE.read_text(encoding="utf-8").replace(
        "| link, fmu, controller, timing, base |", "| link, fmu, controller, base |"
    )
    edges = [("quadcosim.scenarios.spec.scenario", "quadcosim.timing.deployment")]
    assert len(tool.crossings(edges, tool.allowed_imports(text))) == 1
    assert tool.crossings(edges, tool.allowed_imports(tool.ARCHITECTURE.read_text("utf-8"))) == []
