"""Check the import rules of pyproject.toml ([tool.importlinter]) with import-linter.

    python tools/check_imports.py          exit 0 when every contract is kept, no two modules
                                           import each other through any chain, and every
                                           import is one docs/architecture.md's layer table
                                           allows ("may import"), else 1

import-linter reads the package from the file system. In this checkout the subpackages live
beside quadcosim/ (fmu/, controller/, link/, scenarios/) and an install maps them into
quadcosim.* (pyproject's package-dir), so run from here it would see only quadcosim/. This
script lays the sources out as the install does, in a temporary folder, and runs
`lint-imports` there; `lay_out` and `lint` are used by tests/tools/test_check_imports.py too.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = ROOT / "pyproject.toml"
ARCHITECTURE = ROOT / "docs" / "architecture.md"
PARTS = ("scenarios", "link", "fmu", "controller", "timing")
"""The subpackages the layer table names by their folder; quadcosim.cli* is "cli", the rest of
quadcosim's own modules "base"."""
TABLE_ROW = re.compile(r"^\| [^|]+ \| `quadcosim\.(\w+)`[^|]* \| ([^|]+) \|$", re.M)


def lay_out(destination: Path) -> Path:
    """Copy every package's .py files to destination/<package path>; returns destination."""
    setuptools = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))["tool"]["setuptools"]
    mapping: dict[str, str] = setuptools["package-dir"]
    for package in setuptools["packages"]:
        source = _source_folder(package, mapping)
        target = destination.joinpath(*package.split("."))
        target.mkdir(parents=True, exist_ok=True)
        for module in source.glob("*.py"):
            shutil.copy2(module, target / module.name)
    return destination


def _source_folder(package: str, mapping: dict[str, str]) -> Path:
    """The checkout folder of a package: its nearest mapped parent's folder plus the rest."""
    parts = package.split(".")
    for cut in range(len(parts), 0, -1):
        parent = ".".join(parts[:cut])
        if parent in mapping:
            return ROOT.joinpath(mapping[parent], *parts[cut:])
    return ROOT.joinpath(*parts)


def lint(tree: Path) -> subprocess.CompletedProcess:
    """Run lint-imports with pyproject's contracts on the laid-out tree."""
    return _in_tree(tree, [_lint_imports(), "--no-cache", "--no-logo", str(PYPROJECT)])


def _in_tree(tree: Path, command: list[str]) -> subprocess.CompletedProcess:
    """Run `command` in the laid-out tree, with the tree's quadcosim the one imported."""
    environment = {**os.environ, "PYTHONPATH": str(tree)}
    return subprocess.run(
        command, cwd=tree, env=environment, capture_output=True, text=True, check=False
    )


def _lint_imports() -> str:
    beside = Path(sys.executable).with_name("lint-imports")
    return str(beside) if beside.exists() else "lint-imports"


CYCLE_PROBE = """
import json, grimp
graph = grimp.build_graph("quadcosim")
cycles = set()
for importer in graph.modules:
    for imported in graph.find_modules_directly_imported_by(importer):
        if graph.chain_exists(importer=imported, imported=importer):
            cycles.add(tuple(sorted((importer, imported))))
print(json.dumps(sorted(cycles)))
"""
"""grimp (import-linter's graph) counts every import statement, TYPE_CHECKING ones too."""


def import_cycles(tree: Path) -> list[tuple[str, str]]:
    """Pairs of modules (a, b) where a imports b and b reaches a again: a cycle."""
    done = _in_tree(tree, [sys.executable, "-c", CYCLE_PROBE])
    if done.returncode != 0:
        raise RuntimeError(f"the import-cycle probe failed: {done.stderr.strip()}")
    return [tuple(pair) for pair in json.loads(done.stdout)]


EDGE_PROBE = """
import json, grimp
graph = grimp.build_graph("quadcosim")
edges = {(a, b) for a in graph.modules for b in graph.find_modules_directly_imported_by(a)}
print(json.dumps(sorted(edges)))
"""


def layer_of(module: str) -> str:
    """The layer table's name for a quadcosim module: a PARTS folder, "cli" or "base"."""
    name = module.split(".")[1] if "." in module else "base"
    return name if name in PARTS else "cli" if name.startswith("cli") else "base"


def allowed_imports(text: str) -> dict[str, set[str]]:
    """docs/architecture.md's layer table: layer -> the layers it may import."""
    allowed: dict[str, set[str]] = {}
    for first, may in TABLE_ROW.findall(text):
        layer = layer_of(f"quadcosim.{first}")
        words = set(re.findall(r"[a-z]+", may))
        allowed[layer] = {*PARTS, "base"} if "everything" in words else words & {*PARTS, "base"}
    return allowed


def crossings(edges: list[tuple[str, str]], allowed: dict[str, set[str]]) -> list[str]:
    """The imports between layers that the table does not allow, as "a -> b (x may import ...)"."""
    found = []
    for importer, imported in edges:
        a, b = layer_of(importer), layer_of(imported)
        if a != b and b not in allowed.get(a, set()):
            may = ", ".join(sorted(allowed.get(a, set()))) or "nothing"
            found.append(f"{importer} -> {imported} ({a} may import {may}: {ARCHITECTURE.name})")
    return found


def table_crossings(tree: Path) -> list[str]:
    """Every direct import of the laid-out tree that docs/architecture.md's table forbids."""
    done = _in_tree(tree, [sys.executable, "-c", EDGE_PROBE])
    if done.returncode != 0:
        raise RuntimeError(f"the import probe failed: {done.stderr.strip()}")
    edges = [tuple(edge) for edge in json.loads(done.stdout)]
    return crossings(edges, allowed_imports(ARCHITECTURE.read_text(encoding="utf-8")))


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="quadcosim-imports-") as folder:
        tree = lay_out(Path(folder))
        done = lint(tree)
        cycles = import_cycles(tree)
        crossed = table_crossings(tree)
    print(done.stdout, end="")
    print(done.stderr, end="", file=sys.stderr)
    for a, b in cycles:
        print(f"import cycle: {a} <-> {b}", file=sys.stderr)
    print(f"Import cycles: {len(cycles)}.")
    for crossing in crossed:
        print(f"crosses the layer table: {crossing}", file=sys.stderr)
    print(f"Imports the layer table forbids: {len(crossed)}.")
    return 0 if done.returncode == 0 and not cycles and not crossed else 1


if __name__ == "__main__":
    sys.exit(main())
