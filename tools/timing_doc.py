"""docs/timing.md's calibration tables, rendered from bench/results/timing_calibration.json.

    python tools/timing_doc.py render    rewrite the generated section
    python tools/timing_doc.py check     exit 1 when it differs from the results file

The section is the text between `<!-- timing:calibration -->` and `<!-- /timing -->`. The
results file is what `quadcosim timing calibrate --out DIR` wrote (DIR/timing_calibration.json,
copied to bench/results/). Numbers are never typed by hand.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "timing.md"
RESULTS = ROOT / "bench" / "results" / "timing_calibration.json"
SECTION = re.compile(r"(<!-- timing:calibration -->\n)(.*?)(<!-- /timing -->)", re.S)
DAQP_RESULTS = ROOT / "bench" / "results" / "timing_calibration_daqp.json"
DAQP_SECTION = re.compile(r"(<!-- timing:daqp -->\n)(.*?)(<!-- /timing -->)", re.S)


def _row(cells: list[object]) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _table(columns: list[str], rows: list[list[object]]) -> list[str]:
    return [_row(columns), _row(["---"] * len(columns)), *(_row(r) for r in rows), ""]


def _pct(error: float) -> str:
    return f"{100.0 * error:+.1f} %"


def _magnitude(error: float) -> str:
    """A worst error: its magnitude (the fit stores |error|; the points' rows give the sign)."""
    return f"{100.0 * abs(error):.1f} %"


def _records(section: dict) -> list[dict]:
    """The columns of a fit's records back as one dict per record."""
    columns = section["records"]
    names = list(columns)
    return [dict(zip(names, values, strict=True)) for values in zip(*columns.values(), strict=True)]


def _figures(results: dict) -> list[str]:
    cores = results["cores"]
    names = list(cores)
    rows = []
    for part in ("qp", "kernels"):
        for key in cores[names[0]][part]["figures"]:
            table = "osqp" if part == "qp" else "kernels"
            rows.append(
                [f"`{table}.{key}`", *(f"{cores[n][part]['figures'][key]:.4g}" for n in names)]
            )
    header = ["figure (cycles)", *(f"{n} ({cores[n]['target']})" for n in names)]
    lines = _table(header, rows)
    worst = []
    for n in names:
        for part in ("qp", "kernels"):
            s = cores[n][part]
            worst.append(
                [
                    n,
                    part,
                    _magnitude(s["worst_fitted_error"]),
                    _magnitude(s["worst_held_out_error"]),
                ]
            )
    lines += _table(["core", "fit", "worst fitted error", "worst held-out error"], worst)
    return lines


def _qp_points(results: dict) -> list[str]:
    rows = []
    for name, core in results["cores"].items():
        records = _records(core["qp"])
        for point in dict.fromkeys(r["point"] for r in records):
            for kind in ("solve", "factorisation"):
                chosen = [r for r in records if r["point"] == point and r["kind"] == kind]
                if not chosen:
                    continue
                iterations = [r["iterations"] for r in chosen] if kind == "solve" else []
                rows.append(
                    [
                        name,
                        point,
                        "held out" if chosen[0]["held_out"] else "fitted",
                        kind,
                        len(chosen),
                        f"{min(iterations)}–{max(iterations)}" if iterations else "—",
                        f"{statistics.mean(r['cycles'] for r in chosen):,.0f}",
                        f"{statistics.mean(r['predicted_cycles'] for r in chosen):,.0f}",
                        _pct(max((r["error"] for r in chosen), key=abs)),
                    ]
                )
    columns = ["core", "QP point", "", "region", "regions", "iterations", "measured cycles (mean)"]
    return _table([*columns, "predicted (mean)", "worst error"], rows)


def _qp_regions(results: dict) -> list[str]:
    rows = []
    for name, core in results["cores"].items():
        for r in _records(core["qp"]):
            iterations = (
                f"{r['iterations']} / {r['desktop_iterations']}" if r["kind"] == "solve" else "—"
            )
            rows.append(
                [
                    name,
                    r["point"],
                    "held out" if r["held_out"] else "fitted",
                    r["kind"],
                    r["step"],
                    iterations,
                    f"{r['cycles']:,}",
                    f"{r['predicted_cycles']:,.0f}",
                    _pct(r["error"]),
                ]
            )
    columns = ["core", "QP point", "", "region", "step", "iterations (target / desktop)"]
    return _table([*columns, "measured cycles", "predicted", "error"], rows)


def _kernels(results: dict) -> list[str]:
    rows = []
    for name, core in results["cores"].items():
        records = _records(core["kernels"])
        for kind in dict.fromkeys(r["kind"] for r in records):
            chosen = [r for r in records if r["kind"] == kind]
            for held_out in (False, True):
                part = [r for r in chosen if r["held_out"] == held_out]
                if not part:
                    continue
                cycles = [r["cycles"] for r in part]
                rows.append(
                    [
                        name,
                        kind,
                        "held out" if held_out else "fitted",
                        len(part),
                        f"{statistics.mean(cycles):,.0f} ({min(cycles):,}–{max(cycles):,})",
                        f"{statistics.mean(r['predicted_cycles'] for r in part):,.0f}",
                        _pct(max((r["error"] for r in part), key=abs)),
                    ]
                )
    columns = ["core", "region", "", "regions", "measured cycles mean (min–max)", "predicted mean"]
    return _table([*columns, "worst error"], rows)


def _agreement(results: dict) -> list[str]:
    rows = []
    for name, core in results["cores"].items():
        solves = [r for r in _records(core["qp"]) if r["kind"] == "solve"]
        same = sum(r["iterations"] == r["desktop_iterations"] for r in solves)
        capped = sum(r["status"] != 1 for r in solves)
        ratios = [r["iterations"] / r["desktop_iterations"] for r in solves if r["status"] == 1]
        twins = ", ".join(f"{k} {v:.1e}" for k, v in core["twin_differences"].items())
        rows.append(
            [
                name,
                len(solves),
                same,
                capped,
                f"{statistics.median(ratios):.2f}",
                f"{max(ratios):.2f}",
                twins,
            ]
        )
    columns = ["core", "solves", "same iterations", "not solved to tolerance (max_iter)"]
    columns += ["median ratio", "max ratio", "C twins vs Python (largest relative difference)"]
    return _table(columns, rows)


def _paper_and_published(results: dict) -> list[str]:
    paper = results["paper"]
    lines = [
        f"`paper`: the `stm32f405` QP figures times {paper['scale']:.4g}. On that target the "
        f"parallel controller's {paper['solves']} figure-8 solves take "
        f"{paper['base_mean_ms']:.3f} ms on average; scaled, the mean is the paper's "
        f"{paper['mean_ms']} ms and the longest solve {paper['max_ms']:.3f} ms (the paper: "
        f"{paper['paper_max_ms']} ms).",
        "",
    ]
    rows = [
        [
            p["published"],
            f"{p['published_us']:,.0f}",
            p["model"],
            f"{p['model_us']:,.0f}",
            "—" if p["model_max_us"] is None else f"{p['model_max_us']:,.0f}",
        ]
        for p in results["published"]
    ]
    return lines + _table(["published", "µs", "the model", "mean µs", "max µs"], rows)


def section(results: dict) -> str:
    """The markdown of the calibration's results."""
    tools = "; ".join(results["tools"].values())
    lines = [
        f"`{results['command']}` on {results['created']} ({results['machine']}; {tools}). "
        f"Solver: {results['solver']}.",
        "",
        "Fitted figures, and the worst errors of the fit:",
        "",
        *_figures(results),
        "QP points (each solve of a point is a region; the held-out points' sizes were never "
        "fitted):",
        "",
        *_qp_points(results),
        "Fixed-cost pieces (the held-out regions are every fourth step, and all 16-row "
        "reference builds):",
        "",
        *_kernels(results),
        "Single precision on the target against the desktop's double precision, for the same "
        "QPs from the same warm starts (iterations target / desktop):",
        "",
        *_agreement(results),
        *_paper_and_published(results),
        "<details><summary>Every QP region: predicted against measured</summary>",
        "",
        *_qp_regions(results),
        "</details>",
        "",
    ]
    return "\n".join(lines)


def daqp_section(results: dict) -> str:
    """The markdown of DAQP's calibration (`timing calibrate --daqp-sources`)."""
    cores = results["cores"]
    names = list(cores)
    keys = list(cores[names[0]]["daqp"]["figures"])
    figures = [[f"`daqp.{k}`", *(f"{cores[n]['daqp']['figures'][k]:.4g}" for n in names)]
               for k in keys]  # fmt: skip
    worst = [[n, _magnitude(cores[n]["daqp"]["worst_fitted_error"]),
              _magnitude(cores[n]["daqp"]["worst_held_out_error"])] for n in names]  # fmt: skip
    excluded = [[n, point, reason] for n in names for point, reason in cores[n]["excluded"].items()]
    renamed = {"cores": {n: {"qp": cores[n]["daqp"]} for n in names}}
    lines = [
        f"Solver: {results['solver']}; {results['plan']['solves_per_point']} solves per QP "
        "point, flown on DAQP.",
        "",
        *_table(["figure (cycles)", *(f"{n} ({cores[n]['target']})" for n in names)], figures),
        *_table(["core", "worst fitted error", "worst held-out error"], worst),
        *_qp_points(renamed),
        "Points left out (their emulated solves did what the flown solver does not):",
        "",
        *(_table(["core", "QP point", "why"], excluded) if excluded else ["none", ""]),
        "<details><summary>Every DAQP region: predicted against measured</summary>",
        "",
        *_qp_regions(renamed),
        "</details>",
        "",
    ]
    return "\n".join(lines)


def render(text: str, results: dict, daqp: dict | None = None) -> str:
    if not SECTION.search(text):
        raise SystemExit(f"{DOC}: no <!-- timing:calibration --> section")
    text = SECTION.sub(lambda m: m.group(1) + section(results) + m.group(3), text, count=1)
    if daqp is not None and DAQP_SECTION.search(text):
        text = DAQP_SECTION.sub(lambda m: m.group(1) + daqp_section(daqp) + m.group(3), text)
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("render", "check"))
    args = parser.parse_args(argv)
    text = DOC.read_text()
    daqp = json.loads(DAQP_RESULTS.read_text()) if DAQP_RESULTS.is_file() else None
    rendered = render(text, json.loads(RESULTS.read_text()), daqp)
    if args.action == "check":
        if rendered != text:
            print(f"{DOC} differs from {RESULTS}: run python tools/timing_doc.py render")
            return 1
        return 0
    DOC.write_text(rendered)
    return 0


if __name__ == "__main__":
    sys.exit(main())
