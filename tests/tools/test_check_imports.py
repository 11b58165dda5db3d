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


@pytest.mark.parametrize(
    ("module", "statement", "contract"),
    [
        (
            "quadcosim.fmu.plant",
            "import quadcosim.controller.mixer",
            "The plant and the controllers know nothing of each other BROKEN",
        ),
        ("quadcosim.link.wire.codec", "import quadcosim.scenarios.run", "Layers: cli > scenarios"),
        ("quadcosim.controller.mpc", "import quadcosim.link.wire.codec", "Layers: cli > scenarios"),
        ("quadcosim.contract", "import quadcosim.controller.mixer", "Layers: cli > scenarios"),
        (
            "quadcosim.scenarios.executor.landed",
            "import quadcosim.scenarios.campaign.rows",
            "Inside scenarios: campaign | experiments > the flight executor",
        ),
        (
            "quadcosim.scenarios.simulate",
            "import quadcosim.scenarios.executor.landed",
            "Inside scenarios: campaign | experiments > the flight executor",
        ),
        (
            "quadcosim.scenarios.executor.spool",
            "import quadcosim.scenarios.outputs",
            "The flight executor imports no output",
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
