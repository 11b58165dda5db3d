"""Every reference in the docs and the sources points at something: a path of the tree that
exists, a section of a doc that has that heading, no section of a file the repository does not
hold (the starting SPEC)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HISTORY = {"CHANGELOG.md"}
"""Names what was, on purpose: its old paths are not references."""
DELIBERATELY_MISSING = {
    "tests/tools/test_benchmarks_doc.py": {"bench/x.py"},
}
"""The negative controls of tests that check paths: names no tree should have."""
PLACEHOLDER = re.compile(r"/[A-Z][A-Z_]*(?:\.\w+)?(?:/|$)")
"""A path segment that stands for a name (bench/results/NAME.json, DIR/result.json)."""
TEXT_SUFFIXES = {".md", ".py", ".c", ".h", ".toml", ".sh", ".txt", ".xml"}


def tracked_files() -> list[str]:
    done = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True, timeout=60
    )
    return done.stdout.split()


TRACKED = tracked_files()
TOP_FOLDERS = sorted({name.split("/")[0] for name in TRACKED if "/" in name})
SOURCES = [
    name
    for name in TRACKED
    if Path(name).suffix in TEXT_SUFFIXES
    and name not in HISTORY
    and "/include/" not in name
    and name != "tests/tools/test_doc_references.py"  # its strings are the negative controls
]
PATH = re.compile(
    rf"(?<![\w/~.$-])(?:{'|'.join(map(re.escape, TOP_FOLDERS))})/[\w./-]*[\w/](?![\w<{{*])"
)
"""A path from a top-level folder of the tree; one with a placeholder (NAME, <x>, {x}, *)
goes on past the match and is left out."""
DOC = r"(?P<doc>docs/[\w-]+\.md|README(?:\.md)?)"
NUMBERED = re.compile(DOC + r",? (?:§ ?|section )(?P<number>\d+)")
TITLED = re.compile(DOC + r",? \"(?P<title>[^\"]+)\"")


def tree_paths(text: str) -> set[str]:
    return {p.rstrip(".") for p in PATH.findall(text) if not PLACEHOLDER.search(p)}


def headings(doc: str) -> list[str]:
    path = ROOT / (doc if doc.endswith(".md") else doc + ".md")
    text = path.read_text(encoding="utf-8")
    return [line.lstrip("#").strip() for line in text.splitlines() if line.startswith("#")]


def _missing_sections(text: str) -> list[str]:
    missing = []
    for match in NUMBERED.finditer(text):
        number = match["number"]
        if not any(re.match(rf"{number}[. ]", h) for h in headings(match["doc"])):
            missing.append(match[0])
    for match in TITLED.finditer(text):
        title = " ".join(match["title"].split()).lower()
        if not any(title in h.lower().replace("`", "") for h in headings(match["doc"])):
            missing.append(match[0])
    return missing


def test_the_checks_catch_what_points_at_nothing() -> None:
    """Negative controls: a missing path, a missing numbered and a missing titled section."""
    text = 'see `tests/fmu/Nope.py`, docs/mavlink.md §99 and docs/fmu.md, "No such heading"'
    assert {p for p in tree_paths(text) if not (ROOT / p).exists()} == {"tests/fmu/Nope.py"}
    assert len(_missing_sections(text)) == 2
    assert tree_paths("bench/results/NAME.json and runs/<scenario> and ~/x/docs/a.md") == set()
    assert _missing_sections('docs/mavlink.md §5 and docs/fmu.md, "Guards"') == []


@pytest.mark.parametrize("name", SOURCES)
def test_every_reference_points_at_something(name: str) -> None:
    text = (ROOT / name).read_text(encoding="utf-8", errors="replace")
    missing_ok = DELIBERATELY_MISSING.get(name, set())
    problems = sorted(
        p for p in tree_paths(text) if not (ROOT / p).exists() and p not in missing_ok
    )
    problems += _missing_sections(text)
    problems += sorted(set(re.findall(r"SPEC(?:\.md)? ?§ ?\d+", text)))
    assert problems == [], f"{name} points at nothing: {problems}"


def test_the_own_plant_walk_through_names_the_files_it_uses() -> None:
    """docs/own-plant.md is followed step by step: it names tree files (checked above)."""
    assert tree_paths((ROOT / "docs" / "own-plant.md").read_text(encoding="utf-8"))
