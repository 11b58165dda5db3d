"""The deployment campaigns' evidence: store their statistics, render docs/controllers.md's section.

    python tools/deployment_results.py store DEPLOY_DIR MPC_DIR   the statistics of a run of
                                                  `deployment` (DEPLOY_DIR) and of
                                                  `deployment-mpc` (MPC_DIR), e.g. by `quadcosim
                                                  campaign run`, into docs/results/ (STORED)
    python tools/deployment_results.py store-mpc MPC_DIR   only `deployment-mpc`'s statistics
                                                  anew (`deployment`'s stored ones kept)
    python tools/deployment_results.py render    rewrite the generated blocks of
                                                  docs/controllers.md ("On a flight computer")
    python tools/deployment_results.py check     exit 1 when they are out of date

The statistics are quadcosim.scenarios.campaign.deployment_evidence's (medians with
bootstrap 95 % CIs, paired differences with Holm-corrected Wilcoxon p-values). The blocks sit
between `<!-- deployment:NAME -->` and `<!-- /deployment -->`.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from marked_blocks import render_blocks, write_or_check

from quadcosim.scenarios.campaign.deployment_evidence import (
    BASE_ARM,
    CHALLENGERS,
    TARGETS,
    deployment_statistics,
    mpc_statistics,
)
from quadcosim.scenarios.campaign.paired_tests import SIGNIFICANCE
from quadcosim.scenarios.campaign.report_document import markdown_table
from quadcosim.scenarios.campaign.report_wording import format_p

ROOT = Path(__file__).resolve().parent.parent
STORED = ROOT / "docs" / "results" / "deployment.json"
DOC = ROOT / "docs" / "controllers.md"
BEGIN, END = "<!-- deployment:{name} -->", "<!-- /deployment -->"


def store(deployment: Path | None, mpc: Path) -> None:
    """Store the statistics of both campaigns' folders (deployment None: keep the stored
    `deployment` part, e.g. when only `deployment-mpc` was flown again)."""
    if deployment is None:
        kept = json.loads(STORED.read_text(encoding="utf-8"))["deployment"]
        evidence = {"deployment": kept, "mpc": mpc_statistics(mpc)}
    else:
        evidence = {"deployment": deployment_statistics(deployment), "mpc": mpc_statistics(mpc)}
    for part in evidence.values():  # the samples' values served the paired tests
        for group in part["groups"]:
            for key in [k for k in group if k == "samples" or k.endswith("_values")]:
                del group[key]
    STORED.parent.mkdir(parents=True, exist_ok=True)
    STORED.write_text(json.dumps(evidence, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    print(f"stored {STORED}")


# ------------------------------------------------------------------------------- rendering


def _mm(value: float | None) -> str:
    return "–" if value is None else f"{1000.0 * value:.1f}"


def _percent(value: float | None) -> str:
    return "–" if value is None else f"{100.0 * value:.1f} %"


def _cell(summary: Sequence[float | None], shown: Any) -> str:
    median, low, high = summary
    if median is None:
        return "–"
    if low is None:
        return shown(median)
    return f"{shown(median)} [{shown(low)}, {shown(high)}]"


def _diverged(group: Mapping[str, Any]) -> str:
    return f" ({group['diverged']} div.)" if group["diverged"] else ""


def verdict(record: Mapping[str, Any]) -> str:
    """ "better" / "worse" (a against b, lower is better) / "no difference" at p_holm < 0.05."""
    if record["median_diff"] is None or record["p_holm"] is None:
        return "not compared"
    if record["p_holm"] >= SIGNIFICANCE or record["median_diff"] == 0.0:
        return "no difference"
    return "better" if record["median_diff"] < 0.0 else "worse"


def _diff_cell(record: Mapping[str, Any], shown: Any) -> str:
    interval = record["ci95"] or [None, None]
    return (
        f"{shown(record['median_diff'])} [{shown(interval[0])}, {shown(interval[1])}], "
        f"p_holm {format_p(record['p_holm'])}"
    )


def _index(records: list[dict[str, Any]], *keys: str) -> dict[tuple, dict[str, Any]]:
    return {tuple(r[k] for k in keys): r for r in records}


def tracking_table(part: Mapping[str, Any]) -> str:
    groups = _index(part["groups"], "scenario", "controller", "target")
    effect = _index(part["target_effect"], "scenario", "controller", "target")
    rows = []
    for s in part["scenarios"]:
        for c in part["controllers"]:
            cells = [_cell(groups[(s, c, t)]["rmse_m"], _mm) + _diverged(groups[(s, c, t)])
                     for t in TARGETS]  # fmt: skip
            rows.append([s, c, *cells, _diff_cell(effect[(s, c, "stm32f405")], _mm)])
    header = ["scenario", "controller", *(f"{t} RMSE mm" for t in TARGETS),
              "stm32f405 − ideal mm (paired)"]  # fmt: skip
    return markdown_table(header, rows)


def best_table(part: Mapping[str, Any]) -> str:
    groups = _index(part["groups"], "scenario", "controller", "target")

    def named(record: Mapping[str, Any], side: str) -> str:
        group = groups[(record["scenario"], record[side], record["target"])]
        return f"{record[side]} {_cell(group['rmse_m'], _mm)}"

    rows = [
        [r["target"], r["scenario"], named(r, "a"), named(r, "b"),
         f"{_diff_cell(r, _mm)}: {verdict(r)}"]
        for r in part["best"]
    ]  # fmt: skip
    header = ["target", "scenario", "best: median RMSE mm", "next", "best − next mm (paired)"]
    return markdown_table(header, rows)


def deadlines_table(part: Mapping[str, Any]) -> str:
    groups = _index(part["groups"], "scenario", "controller", "target")
    rows = []
    for c in part["controllers"]:
        for s in part["scenarios"]:
            h7, f4 = groups[(s, c, "stm32h743")], groups[(s, c, "stm32f405")]
            rows.append([
                c, s, _cell(h7["deadline_miss_fraction"], _percent),
                _cell(f4["deadline_miss_fraction"], _percent),
                _cell(f4["command_response_ms_p99"], lambda v: f"{v:.1f}"),
                f"{f4['diverged']} of {f4['n']}",
            ])  # fmt: skip
    header = ["controller", "scenario", "stm32h743 deadlines missed", "stm32f405 deadlines missed",
              "stm32f405 command p99 ms", "stm32f405 diverged"]  # fmt: skip
    return markdown_table(header, rows)


def architecture_table(part: Mapping[str, Any]) -> str:
    pairs = _index(part["architecture"], "scenario", "target", "a", "b")
    rows = []
    for a, others in CHALLENGERS.items():
        for b in others:
            for s in part["scenarios"]:
                cells = [f"{_diff_cell(pairs[(s, t, a, b)], _mm)}: {verdict(pairs[(s, t, a, b)])}"
                         for t in TARGETS]  # fmt: skip
                rows.append([f"{a} − {b}", s, *cells])
    return markdown_table(["pair", "scenario", *(f"{t} mm" for t in TARGETS)], rows)


def mpc_table(part: Mapping[str, Any]) -> str:
    paired = _index(part["paired"], "scenario", "arm", "controller", "metric")
    rows = []
    for g in part["groups"]:
        key = (g["scenario"], g["arm"], g["controller"])
        base = g["arm"] == BASE_ARM
        rows.append([
            g["scenario"], g["controller"], g["arm"], _cell(g["rmse_m"], _mm) + _diverged(g),
            _cell(g["deadline_miss_fraction"], _percent),
            "—" if base else _diff_cell(paired[(*key, "rmse_m")], _mm),
            "—" if base else _diff_cell(paired[(*key, "deadline_miss_fraction")], _percent),
        ])  # fmt: skip
    header = ["scenario", "controller", "MPC", "RMSE mm", "deadlines missed",
              f"RMSE − {BASE_ARM} mm (paired)", f"missed − {BASE_ARM} (paired)"]  # fmt: skip
    return markdown_table(header, rows)


def answers(evidence: Mapping[str, Any]) -> str:
    """The four questions answered in one line each, from the same statistics as the tables."""
    part, mpc = evidence["deployment"], evidence["mpc"]
    groups = _index(part["groups"], "scenario", "controller", "target")
    remark = {"better": "", "no difference": " (level with {b})", "not compared": " (no data)",
              "worse": " (lower median, but paired worse than {b})"}  # fmt: skip
    best = "; ".join(
        f"{t}: "
        + ", ".join(
            f"{r['scenario']} {r['a']}" + remark[verdict(r)].format(b=r["b"])
            for r in part["best"]
            if r["target"] == t
        )
        for t in TARGETS
    )
    deadlines = []
    for c in part["controllers"]:
        worst = {t: max(groups[(s, c, t)]["deadline_miss_fraction"][0] or 0.0
                        for s in part["scenarios"]) for t in TARGETS[1:]}  # fmt: skip
        missed = [t for t in TARGETS[1:] if worst[t] > 0.0]
        where = f"misses from {missed[0]} on" if missed else "meets every deadline on both"
        shown = ", ".join(f"{t} {_percent(worst[t])}" for t in TARGETS[1:])
        deadlines.append(f"{c} {where} (worst median {shown})")
    architecture = []
    for t in TARGETS:
        tally = {"better": 0, "worse": 0, "no difference": 0, "not compared": 0}
        for r in part["architecture"]:
            if r["target"] == t:
                tally[verdict(r)] += 1
        architecture.append(f"{t}: better in {tally['better']}, worse in {tally['worse']}, "
                            f"level in {tally['no difference']} of "
                            f"{sum(tally.values())}")  # fmt: skip
    arms = []
    for g in mpc["groups"]:
        if g["controller"] == "mpc":
            arms.append(f"{g['scenario']} {g['arm']}: misses "
                        f"{_percent(g['deadline_miss_fraction'][0])}, RMSE {_mm(g['rmse_m'][0])} "
                        f"mm{_diverged(g)}")  # fmt: skip
    return "\n".join([
        f"- **Best tracking** (lowest median RMSE; level: not significantly better than the "
        f"next): {best}.",
        f"- **Deadlines** (the flight's worst task): {'; '.join(deadlines)}.",
        f"- **The parallel controllers against their families' others** (scenario × pair, "
        f"Holm): {'; '.join(architecture)}.",
        f"- **The MPC (`mpc`) on the M4, per arm** (median): {'; '.join(arms)}.",
    ])  # fmt: skip


def flights_line(part: Mapping[str, Any], name: str) -> str:
    flights = part["flights"]
    statuses = ", ".join(f"{v} {k}" for k, v in flights.items() if k != "total")
    return (
        f"`{name}`: {part['description']}; {flights['total']} flights ({statuses}); "
        "medians with bootstrap 95 % CIs (2,000 resamples, percentile), paired differences with "
        "the Wilcoxon signed-rank p, Holm-corrected over each table."
    )


def blocks(evidence: Mapping[str, Any]) -> dict[str, str]:
    deployment, mpc = evidence["deployment"], evidence["mpc"]
    return {
        "flights": flights_line(deployment, "deployment")
        + "\n\n"
        + flights_line(mpc, "deployment-mpc"),
        "tracking": tracking_table(deployment),
        "best": best_table(deployment),
        "deadlines": deadlines_table(deployment),
        "architecture": architecture_table(deployment),
        "mpc": mpc_table(mpc),
        "answers": answers(evidence),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("store", "store-mpc", "render", "check"))
    parser.add_argument(
        "folders", nargs="*", type=Path, help="store: DEPLOY_DIR MPC_DIR; store-mpc: MPC_DIR"
    )
    args = parser.parse_args(argv)
    if args.action == "store":
        if len(args.folders) != 2:
            parser.error("store needs the deployment and the deployment-mpc campaign's folders")
        store(*args.folders)
    if args.action == "store-mpc":
        if len(args.folders) != 1:
            parser.error("store-mpc needs the deployment-mpc campaign's folder")
        store(None, args.folders[0])
    evidence = json.loads(STORED.read_text(encoding="utf-8"))
    rendered = render_blocks(DOC.read_text(encoding="utf-8"), blocks(evidence), BEGIN, END)
    command = "python tools/deployment_results.py render"
    return write_or_check(DOC, rendered, args.action == "check", command)


if __name__ == "__main__":
    sys.exit(main())
