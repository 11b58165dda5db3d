"""docs/benchmarks.md's tables and README.md's times, rendered from bench/results/*.json.

    python tools/benchmarks.py render    rewrite every generated section and time
    python tools/benchmarks.py check     exit 1 when one differs from its results file

A section of docs/benchmarks.md is the text between `<!-- bench:NAME -->` and `<!-- /bench -->`;
it is rendered from bench/results/NAME.json when that file has "tables" (and "goals"): the
command that made it, the machine, every table and every goal with its verdict. A time in
README.md is the text between `<!-- bench-time:NAME -->` and `<!-- /bench-time -->`, NAME one of
README_TIMES; its results file is required. Numbers are never typed by hand.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "benchmarks.md"
README = ROOT / "README.md"
RESULTS = ROOT / "bench" / "results"
SECTION = re.compile(r"(<!-- bench:(?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- /bench -->)", re.S)
TIME = re.compile(
    r"(<!-- bench-time:(?P<name>[\w-]+) -->)(?P<body>.*?)(<!-- /bench-time -->)", re.S
)
MADE_BY = {
    "startup_fresh": "python bench/startup.py --fresh",
    "suite_time": "python bench/suite_time.py",
}
"""Each results file the README's times read -> the command that writes it."""


def section(document: dict) -> str:
    """The markdown of one benchmark's results."""
    machine = document.get("machine", {})
    cpu = f" ({machine['cpu_model']}; {_loop_text(machine)})" if "cpu_model" in machine else ""
    lines = [
        f"`{document['command']}` on {machine.get('cpus', '?')} CPUs{cpu}, "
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


LOADED_SUITE = "loaded_suite"
"""bench/loaded_suite.sh's section: one row per results file bench/results/loaded_suite*.json."""


def loaded_suite_section(results: Path = RESULTS) -> str:
    """The loaded-suite runs, oldest first: when, at which commit, how SIGINT stood, rounds."""
    documents = [
        json.loads(p.read_text(encoding="utf-8")) for p in results.glob("loaded_suite*.json")
    ]
    lines = [
        _row(
            [
                "date (UTC)",
                "commit",
                "busy loops",
                "SIGINT",
                "rounds passed",
                "wall s: median (min–max)",
                "tests",
            ]
        ),
        _row(["---"] * 7),
    ]
    for d in sorted(documents, key=lambda d: d["date_utc"]):
        wall = d["wall_s"]
        lines.append(
            _row(
                [
                    d["date_utc"][:16].replace("T", " "),
                    d.get("commit", "?"),
                    d["load_processes"],
                    "ignored" if d.get("sigint_ignored") else "default",
                    f"{d['passed_rounds']} of {len(d['rounds'])}",
                    f"{wall['median']:.0f} ({wall['min']:.0f}–{wall['max']:.0f})",
                    d["rounds"][-1]["summary"].split(" in ")[0],
                ]
            )
        )
    return "\n".join(lines) + "\n"


def _row(cells: list) -> str:
    return "| " + " | ".join(str(cell) for cell in cells) + " |"


def render(text: str, results: Path = RESULTS) -> str:
    """The doc with every section whose results file has tables rendered from it."""

    def replace(match: re.Match) -> str:
        if match["name"] == LOADED_SUITE:
            return match.group(1) + loaded_suite_section(results) + match.group(4)
        path = results / f"{match['name']}.json"
        if not path.exists():
            return match.group(0)
        document = json.loads(path.read_text(encoding="utf-8"))
        if "tables" not in document:
            return match.group(0)
        return match.group(1) + section(document) + match.group(4)

    return SECTION.sub(replace, text)


# ---- README.md's times ------------------------------------------------------------------
def _loop_text(machine: dict) -> str:
    """The machine's speed yardstick (bench/bench_results.py): "...Python loop 0.13 s"."""
    return f"3-million-iteration Python loop {machine['python_loop_s']:.2f} s"


def _machine_text(machine: dict) -> str:
    """The machine, its speed and its 1-minute load average at the end of the benchmark:
    "AMD EPYC, 2 cores, 3-million-iteration Python loop 0.13 s, load average 1.2"."""
    return (
        f"{machine['cpu_model']}, {machine['cpus']} cores, {_loop_text(machine)}, "
        f"load average {machine['load_average'][0]:.1f}"
    )


def _seconds(values_s: list[float]) -> str:
    """The median of a benchmark's rounds: "4.8 s" below 10 s, "59 s" above."""
    median_s = statistics.median(values_s)
    return f"{median_s:.1f} s" if median_s < 10 else f"{median_s:.0f} s"


def _minutes(values_s: list[float]) -> str:
    return f"{statistics.median(values_s) / 60.0:.1f} minutes"


def _reference_minutes(document: dict) -> str:
    """The suite on the emulated reference machine (suite_time.py --emulate-reference)."""
    emulated = document.get("emulated_reference")
    return "not measured" if emulated is None else _minutes([emulated["wall_s"]])


README_TIMES = {
    "machine": ("startup_fresh", lambda d: _machine_text(d["machine"])),
    "yardstick": ("startup_fresh", lambda d: f"`{d['machine']['python_loop_command']}`"),
    "pip-install": ("startup_fresh", lambda d: _seconds(d["times_s"]["pip-install"])),
    "compare-first-run": ("startup_fresh", lambda d: _seconds(d["times_s"]["compare-first"])),
    "compare-warm": ("startup_fresh", lambda d: _seconds(d["times_s"]["compare-again"])),
    "suite": ("suite_time", lambda d: _minutes(d["wall_s"])),
    "suite-reference": ("suite_time", lambda d: _reference_minutes(d)),
}
"""A README time's name -> (the results file it reads, what it shows from that file)."""


YARDSTICK_AGREEMENT = 1.25
"""The most two results' yardstick loops may differ (ratio) and still count as one machine: a
VM of the same CPU model ran the loop 0.27 s one day and 0.52 s the next, and one machine's own
runs move by about ±10 % (the best of five)."""


def _machine_problems(documents: dict[str, dict]) -> list[str]:
    """Why README.md cannot name one machine for these results: another CPU or core count, or
    a yardstick loop more than YARDSTICK_AGREEMENT apart."""
    machines = {
        name: f"{d['machine'].get('cpu_model')} x {d['machine'].get('cpus')}"
        for name, d in documents.items()
    }
    if len(set(machines.values())) > 1:
        ran_on = ", ".join(f"{name}.json on {machine}" for name, machine in machines.items())
        return [f"README.md names one machine, its times come from several: {ran_on}"]
    loops_s = {name: d["machine"].get("python_loop_s") for name, d in documents.items()}
    known = [loop_s for loop_s in loops_s.values() if loop_s]
    if known and max(known) > YARDSTICK_AGREEMENT * min(known):
        ran_at = ", ".join(f"{name}.json at {loop_s:.2f} s" for name, loop_s in loops_s.items())
        return [
            f"README.md names one machine, its times come from machines of other speeds "
            f"(yardstick loop {ran_at}): rerun the older benchmark"
        ]
    return []


def readme_times(results: Path = RESULTS) -> tuple[dict[str, str], list[str]]:
    """Every README time whose results file exists, by name, and what keeps the others out."""
    documents, problems = {}, []
    for results_name in dict.fromkeys(results_name for results_name, _ in README_TIMES.values()):
        path = results / f"{results_name}.json"
        if path.exists():
            documents[results_name] = json.loads(path.read_text(encoding="utf-8"))
        else:
            problems.append(f"README.md's times need {path}: run {MADE_BY[results_name]}")
    problems.extend(_machine_problems(documents))
    times = {
        name: show(documents[results_name])
        for name, (results_name, show) in README_TIMES.items()
        if results_name in documents
    }
    return times, problems


def render_times(text: str, results: Path = RESULTS) -> tuple[str, list[str]]:
    """The README with every time it has results for rendered, and why the others are not."""
    times, problems = readme_times(results)

    def replace(match: re.Match) -> str:
        name = match["name"]
        if name not in README_TIMES:
            problems.append(
                f"README.md: unknown bench-time:{name} (known: {', '.join(README_TIMES)})"
            )
        return match.group(1) + times[name] + match.group(4) if name in times else match.group(0)

    return TIME.sub(replace, text), problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("render", "check"))
    args = parser.parse_args(argv)
    doc, readme = DOC.read_text(encoding="utf-8"), README.read_text(encoding="utf-8")
    rendered_doc = render(doc)
    rendered_readme, problems = render_times(readme)
    for problem in dict.fromkeys(problems):
        print(problem, file=sys.stderr)
    if args.action == "render":
        DOC.write_text(rendered_doc, encoding="utf-8")
        README.write_text(rendered_readme, encoding="utf-8")
        print(f"rendered {DOC} and the times in {README}")
        return 1 if problems else 0
    stale = [
        str(path)
        for path, old, new in ((DOC, doc, rendered_doc), (README, readme, rendered_readme))
        if old != new
    ]
    if stale:
        print(f"out of date: {', '.join(stale)} (python tools/benchmarks.py render)")
    if stale or problems:
        return 1
    print(f"{DOC} and the times in {README} match bench/results")
    return 0


if __name__ == "__main__":
    sys.exit(main())
