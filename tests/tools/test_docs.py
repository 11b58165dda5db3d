"""The docs name what a user may type as the registry does (that every path and section they
name exists: tests/tools/test_doc_references.py)."""

from __future__ import annotations

import re
from pathlib import Path

from quadcosim.registry import ALL_CONTROLLER_NAMES, FIRMWARE_CONTROLLER_NAMES

ROOT = Path(__file__).resolve().parents[2]


def test_the_campaign_file_table_lists_every_controller() -> None:
    text = (ROOT / "docs" / "campaigns.md").read_text(encoding="utf-8")
    (row,) = [line for line in text.splitlines() if line.startswith("| `controllers` |")]
    named = re.findall(r"`([a-z-]+)`", row.split("|")[2])
    assert tuple(named) == ALL_CONTROLLER_NAMES + FIRMWARE_CONTROLLER_NAMES, row
