"""docs/benchmarks.md's tables, rendered from the benchmarks' own results (bench/results/*.json).

    python tools/benchmarks.py render    rewrite every generated section of docs/benchmarks.md
    python tools/benchmarks.py check     exit 1 when a section differs from its results file

A section is the text between `<!-- bench:NAME -->` and `<!-- /bench -->`; it is rendered from
bench/results/NAME.json when that file has "tables" (and "goals"): the command that made it,
the machine, every table and every goal with its verdict. Numbers are never typed by hand.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "benchmarks.md"
RESULTS = ROOT / "bench" / "results"
SECTION = re.compile(r"(<!-- bench:(?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- /bench -->)", re.S)


def section(document: dict) -> str:
    """The markdown of one benchmark's results."""
    machine = document.get("machine", {})
    lines = [
        f"`{document['command']}` on {machine.get('cpus', '?')} CPUs, "
        f"{machine.get('platform', '?')}, Python {machine.get('python', '?')}; load average at "
        f"the end {', '.join(f'{v:.1f}' for v in machine.get('load_average', []))}.",
        "",
    ]
    for table in document["tables"]:
        lines += [
            f"{table['title']}:",
            "",
            _row(table["columns"]),
            _row(["---"] * len(table["columns"])),
        ]
        lines += [_row(row) for row in table["rows"]]
        lines.append("")
    if document.get("goals"):
        lines += [_row(["goal", "target", "measured", "verdict"]), _row(["---"] * 4)]
        for g in document["goals"]:
            verdict = "met" if g["met"] else "**not met**"
            lines.append(_row([g["what"], g["target"], g["measured"], verdict]))
        lines.append("")
    return "\n".join(lines)


def _row(cells: list) -> str:
    return "| " + " | ".join(str(cell) for cell in cells) + " |"


def render(text: str, results: Path = RESULTS) -> str:
    """The doc with every section whose results file has tables rendered from it."""

    def replace(match: re.Match) -> str:
        path = results / f"{match['name']}.json"
        if not path.exists():
            return match.group(0)
        document = json.loads(path.read_text(encoding="utf-8"))
        if "tables" not in document:
            return match.group(0)
        return match.group(1) + section(document) + match.group(4)

    return SECTION.sub(replace, text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("render", "check"))
    args = parser.parse_args(argv)
    text = DOC.read_text(encoding="utf-8")
    rendered = render(text)
    if args.action == "render":
        DOC.write_text(rendered, encoding="utf-8")
        print(f"rendered {DOC}")
        return 0
    if rendered != text:
        print(f"{DOC} is out of date: python tools/benchmarks.py render")
        return 1
    print(f"{DOC} matches bench/results")
    return 0


if __name__ == "__main__":
    sys.exit(main())
