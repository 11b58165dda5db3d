"""The deployment campaigns' evidence: store their statistics, render docs/controllers.md's section.

    python tools/deployment_results.py store DEPLOY_DIR MPC_DIR   the statistics of a run of
                                                  `deployment` (DEPLOY_DIR) and of
                                                  `deployment-mpc` (MPC_DIR), e.g. by `quadcosim
                                                  campaign run`, into docs/results/ (STORED)
    python tools/deployment_results.py render    rewrite the generated blocks of
                                                  docs/controllers.md ("On a flight computer")
    python tools/deployment_results.py check     exit 1 when they are out of date

Every statistic is over the paired samples of the campaigns (sample i: the same vehicle, the
same wind on every target, in every arm): medians with bootstrap 95 % CIs and paired
differences with the Wilcoxon signed-rank p, Holm-corrected over each table's family
(scenarios/campaign/estimates.py, paired_tests.py; docs/campaigns.md). The blocks sit between
`<!-- deployment:NAME -->` and `<!-- /deployment -->`.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from quadcosim.registry import FLIGHT_COMPUTER_NAMES
from quadcosim.scenarios.campaign.campaign_folder import read_campaign, read_flights
from quadcosim.scenarios.campaign.estimates import median_and_ci
from quadcosim.scenarios.campaign.paired_tests import SIGNIFICANCE, holm, paired_test
from quadcosim.scenarios.campaign.report_document import markdown_table
from quadcosim.scenarios.campaign.report_wording import format_p
from quadcosim.scenarios.campaign.row_groups import columns_of

ROOT = Path(__file__).resolve().parent.parent
STORED = ROOT / "docs" / "results" / "deployment.json"
DOC = ROOT / "docs" / "controllers.md"
BEGIN, END = "<!-- deployment:{name} -->", "<!-- /deployment -->"
TARGETS = ("ideal", "stm32h743", "stm32f405")
"""The deployment campaign's flight computers, from no compute time to the slowest core."""
CHALLENGERS = {
    "parallel": ("pid", "mpc", "cascade"),
    "parallel-of": ("pid", "mpc-of", "cascade-of"),
}
BASE_ARM = "osqp"
"""The deployment-mpc arm the others are compared with: the default MPC."""
METRICS = ("rmse_m", "deadline_miss_fraction", "command_response_ms_p99")


def _summary(values: np.ndarray) -> list[float | None]:
    """[median, CI low, CI high] of the finite values, None where undefined."""
    return [None if np.isnan(v) else v for v in median_and_ci(values)]


def _flights(columns: Mapping[str, np.ndarray]) -> dict[str, int]:
    statuses, counts = np.unique(columns["status"].astype(str), return_counts=True)
    return {"total": int(len(columns["status"]))} | dict(
        zip(statuses.tolist(), counts.tolist(), strict=True)
    )


def _group(columns: Mapping[str, np.ndarray], mask: np.ndarray) -> dict[str, Any]:
    """The statistics of one group's rows, in sample order."""
    order = np.argsort(columns["sample"][mask])
    group: dict[str, Any] = {
        "n": int(mask.sum()),
        "diverged": int(np.sum(columns["status"][mask] == "diverged")),
        "samples": columns["sample"][mask][order].tolist(),
    }
    for metric in METRICS:
        values = np.asarray(columns[metric][mask], dtype=float)[order]
        group[metric] = _summary(values)
        group[f"{metric}_values"] = values
    return group


def _paired(a: Mapping[str, Any], b: Mapping[str, Any], metric: str) -> dict[str, Any]:
    """Paired test of a − b on the samples both flew."""
    common = sorted(set(a["samples"]) & set(b["samples"]))
    pick = {
        name: np.array([g[f"{metric}_values"][g["samples"].index(s)] for s in common])
        for name, g in (("a", a), ("b", b))
    }
    test = paired_test(pick["a"], pick["b"])
    return test | {"ci95": None if test["ci95"] is None else list(test["ci95"])}


def _with_holm(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    for record, p in zip(records, holm([r["p"] for r in records]), strict=True):
        record["p_holm"] = p
    return records


def deployment_statistics(folder: Path) -> dict[str, Any]:
    """Groups (scenario, controller, target), the target's and the architectures' paired
    effects on the RMSE, from a run of `deployment`."""
    document = read_campaign(folder)
    columns = columns_of(read_flights(folder, document))
    spec = document["campaign"]
    target = np.array([FLIGHT_COMPUTER_NAMES[int(v)] for v in columns["flight_computer"]])
    groups = {}
    for scenario in spec["scenarios"]:
        for controller in spec["controllers"]:
            for name in TARGETS:
                mask = (
                    (columns["scenario"] == scenario)
                    & (columns["controller"] == controller)
                    & (target == name)
                )
                groups[(scenario, controller, name)] = _group(columns, mask)
    effect = _with_holm(
        [
            {"scenario": s, "controller": c, "target": t}
            | _paired(groups[(s, c, t)], groups[(s, c, "ideal")], "rmse_m")
            for s in spec["scenarios"]
            for c in spec["controllers"]
            for t in TARGETS[1:]
        ]
    )
    architecture = _with_holm(
        [
            {"scenario": s, "target": t, "a": a, "b": b}
            | _paired(groups[(s, a, t)], groups[(s, b, t)], "rmse_m")
            for a, others in CHALLENGERS.items()
            for b in others
            for s in spec["scenarios"]
            for t in TARGETS
        ]
    )
    best = []
    for t in TARGETS:
        for s in spec["scenarios"]:
            ranked = sorted(spec["controllers"], key=lambda c: _median(groups[(s, c, t)]))
            pair = {"target": t, "scenario": s, "a": ranked[0], "b": ranked[1]}
            best.append(
                pair | _paired(groups[(s, ranked[0], t)], groups[(s, ranked[1], t)], "rmse_m")
            )
    return {
        "description": spec["description"],
        "samples": spec["samples"],
        "best": _with_holm(best),
        "scenarios": spec["scenarios"],
        "controllers": spec["controllers"],
        "flights": _flights(columns),
        "groups": [
            {"scenario": s, "controller": c, "target": t} | g for (s, c, t), g in groups.items()
        ],
        "target_effect": effect,
        "architecture": architecture,
    }


def mpc_statistics(folder: Path) -> dict[str, Any]:
    """Groups (scenario, arm, controller) and each arm's paired effect against BASE_ARM on the
    RMSE and the deadline misses, from a run of `deployment-mpc` (arm: the scenario file's
    name after its scenario's, e.g. figure8-daqp-np10 -> daqp-np10)."""
    document = read_campaign(folder)
    columns = columns_of(read_flights(folder, document))
    spec = document["campaign"]
    groups = {}
    for location in spec["scenarios"]:
        name = Path(location).stem
        scenario, arm = _split_arm(name)
        for controller in spec["controllers"]:
            mask = (columns["scenario"] == name) & (columns["controller"] == controller)
            groups[(scenario, arm, controller)] = _group(columns, mask)
    paired = _with_holm(
        [
            {"scenario": s, "arm": arm, "controller": c, "metric": metric}
            | _paired(groups[(s, arm, c)], groups[(s, BASE_ARM, c)], metric)
            for (s, arm, c) in groups
            if arm != BASE_ARM
            for metric in ("rmse_m", "deadline_miss_fraction")
        ]
    )
    return {
        "description": spec["description"],
        "samples": spec["samples"],
        "flights": _flights(columns),
        "groups": [
            {"scenario": s, "arm": a, "controller": c} | g for (s, a, c), g in groups.items()
        ],
        "paired": paired,
    }


def _split_arm(name: str) -> tuple[str, str]:
    for arm in ("osqp", "daqp"):
        head, found, tail = name.partition(f"-{arm}")
        if found:
            return head, arm + tail
    raise ValueError(f"{name}: not a deployment-mpc scenario (SCENARIO-osqp..., SCENARIO-daqp...)")


def store(deployment: Path, mpc: Path) -> None:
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
    rows = [
        [r["target"], r["scenario"], f"{r['a']} {_cell(groups[(r['scenario'], r['a'], r['target'])]['rmse_m'], _mm)}",
         f"{r['b']} {_cell(groups[(r['scenario'], r['b'], r['target'])]['rmse_m'], _mm)}",
         f"{_diff_cell(r, _mm)}: {verdict(r)}"]
        for r in part["best"]
    ]  # fmt: skip
    header = ["target", "scenario", "best: median RMSE mm", "next", "best − next mm (paired)"]
    return markdown_table(header, rows)


def _median(group: Mapping[str, Any]) -> float:
    median = group["rmse_m"][0]
    return float("inf") if median is None else median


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
    }


def render(text: str, generated: Mapping[str, str]) -> str:
    for name, block in generated.items():
        begin = BEGIN.format(name=name)
        start = text.find(begin)
        if start < 0:
            continue
        end = text.index(END, start)
        text = text[: start + len(begin)] + "\n" + block + "\n" + text[end:]
    return text


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("store", "render", "check"))
    parser.add_argument("folders", nargs="*", type=Path, help="store: DEPLOY_DIR MPC_DIR")
    args = parser.parse_args(argv)
    if args.action == "store":
        if len(args.folders) != 2:
            parser.error("store needs the deployment and the deployment-mpc campaign's folders")
        store(*args.folders)
    evidence = json.loads(STORED.read_text(encoding="utf-8"))
    text = DOC.read_text(encoding="utf-8")
    rendered = render(text, blocks(evidence))
    if args.action == "check":
        if rendered != text:
            print(
                f"{DOC} is out of date: python tools/deployment_results.py render", file=sys.stderr
            )
            return 1
        return 0
    DOC.write_text(rendered, encoding="utf-8")
    print(f"rendered {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
