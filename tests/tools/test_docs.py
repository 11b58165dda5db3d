"""The docs agree with the tree: the files a walk-through names exist, the names a user may type
are the registry's."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from quadcosim.registry import ALL_CONTROLLER_NAMES

ROOT = Path(__file__).resolve().parents[2]
WALK_THROUGHS = ("docs/own-plant.md",)
TREE_FOLDERS = sorted(p.name for p in ROOT.iterdir() if p.is_dir() and not p.name.startswith("."))


def tree_paths(text: str) -> set[str]:
    """Every path in `text` that starts at a top-level folder of the checkout (tests/fmu/...,
    docs/...); not one under another folder (~/plants/..., .../scenarios/...)."""
    folders = "|".join(map(re.escape, TREE_FOLDERS))
    return set(re.findall(rf"(?<![\w/~.-])(?:{folders})/[\w./-]*[\w/]", text))


def test_a_path_outside_the_tree_is_found() -> None:
    """Negative control: a path the tree lacks is picked up, one elsewhere is not."""
    text = "see `tests/fmu/foreign/Nope.py` and docs/fmu.md, not ~/plants/x.fmu or .../scenarios/a"
    assert tree_paths(text) == {"tests/fmu/foreign/Nope.py", "docs/fmu.md"}


@pytest.mark.parametrize("doc", WALK_THROUGHS)
def test_every_path_a_walk_through_names_exists(doc: str) -> None:
    named = tree_paths((ROOT / doc).read_text(encoding="utf-8"))
    assert named, f"{doc} names no path of the tree"
    assert sorted(p for p in named if not (ROOT / p).exists()) == []


def test_the_campaign_file_table_lists_every_controller() -> None:
    text = (ROOT / "docs" / "campaigns.md").read_text(encoding="utf-8")
    (row,) = [line for line in text.splitlines() if line.startswith("| `controllers` |")]
    named = re.findall(r"`([a-z-]+)`", row.split("|")[2])
    assert tuple(named) == ALL_CONTROLLER_NAMES, row
