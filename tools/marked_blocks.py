"""Generated blocks in a doc: between a begin marker that names the block and an end marker,
the text a tool renders from stored results; and the render-or-check ending the tools share
(campaign_results.py, deployment_results.py, results.py)."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path


def render_blocks(text: str, generated: Mapping[str, str], begin: str, end: str) -> str:
    """text with the content between each block's markers (begin.format(name=NAME) ... end)
    replaced by generated[NAME], wherever the block stands; a block the text lacks is skipped."""
    for name, block in generated.items():
        marker = begin.format(name=name)
        start = text.find(marker)
        while start >= 0:
            stop = text.index(end, start)
            text = text[: start + len(marker)] + "\n" + block + "\n" + text[stop:]
            start = text.find(marker, start + len(marker))
    return text


def write_or_check(doc: Path, rendered: str, check: bool, command: str) -> int:
    """check: 0 when doc already holds `rendered`, else 1 and a line naming `command` (the one
    that renders it); otherwise `rendered` is written into doc. The exit code."""
    if check:
        if rendered != doc.read_text(encoding="utf-8"):
            print(f"{doc} is out of date: {command}", file=sys.stderr)
            return 1
        return 0
    doc.write_text(rendered, encoding="utf-8")
    print(f"rendered {doc}")
    return 0
