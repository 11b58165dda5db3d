"""`quadcosim compare`: summary.json, summary.md beside the paper, figures, per-flight files."""

import json
import math
import multiprocessing
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from quadcosim.errors import INTERRUPTED_EXIT_CODE, InputError, SetupError
from quadcosim.registry import ALL_CONTROLLER_NAMES
from quadcosim.scenarios.executor.flight_spec import FlightSpec
from quadcosim.scenarios.experiments import paper
from quadcosim.scenarios.experiments.compare import (
    Comparison,
    parse_names,
    run_compare,
    summary_markdown,
)
from quadcosim.scenarios.experiments.compare_figures import FIGURE_FILES
from quadcosim.scenarios.experiments.compare_flights import fly_plan
from quadcosim.scenarios.experiments.run import prepare_scenario
from quadcosim.scenarios.flight.flight_record import COMPLETED, INTERRUPTED, FlightRecord
from quadcosim.scenarios.flight.metrics import FLIGHT_METRICS, METRIC_NAMES
from quadcosim.scenarios.output.outputs import RESULT_KEYS

CONTROLLERS = ALL_CONTROLLER_NAMES
"""What compare flies by default: the paper's four and the three offset-free controllers."""
FLIGHTS = 4 * len(CONTROLLERS)
SCENARIOS = ("figure8", "pulse-wind", "continuous-wind", "mismatch")
TABLE_TITLES = (
    "## Goals",
    "## Tracking: nominal figure-8",
    "## Pulse wind",
    "## Continuous wind",
    "## Model mismatch",
    "## Computation",
    "## All flights",
    "## Machine",
)


def quadcosim(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "quadcosim.cli", *args], capture_output=True, text=True, timeout=300
    )


def test_full_comparison_at_one_second(tmp_path) -> None:
    done = quadcosim("compare", "--duration", "1", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    runs = summary["runs"]
    assert len(runs) == FLIGHTS
    assert [(r["scenario"], r["controller"]) for r in runs] == [
        (s, c) for s in SCENARIOS for c in CONTROLLERS
    ]
    for run in runs:
        assert list(run) == list(RESULT_KEYS)
        assert list(run["metrics"]) == list(METRIC_NAMES)
        assert (run["status"], run["steps"], run["duration_s"]) == ("completed", 100, 1.0)
        own = json.loads(
            (tmp_path / "runs" / run["scenario"] / run["controller"] / "result.json").read_text(
                encoding="utf-8"
            )
        )
        assert own["metrics"]["rmse_m"] == run["metrics"]["rmse_m"]
        assert (tmp_path / "runs" / run["scenario"] / run["controller"] / "trajectory.csv").exists()
    assert summary["paper"]["figure8"]["parallel"]["rmse_m"] == 0.047
    assert summary["paper"]["pulse-wind"]["parallel"]["recovery_time_s"] == 0.826
    assert summary["duration_s"] == 1.0
    assert summary["machine"]["cpu_count"] >= 1
    assert len(summary["goals"]) == len(paper.GOALS) + 1
    markdown = (tmp_path / "summary.md").read_text(encoding="utf-8")
    for title in TABLE_TITLES:
        assert title in markdown
    for paper_number in ("0.047", "0.215", "0.826", "2.847", "0.031", "34.0 %", "38.7 %", "2.134"):
        assert paper_number in markdown
    assert "shortened to 1 s" in markdown
    for name in FIGURE_FILES.values():
        assert (tmp_path / name).read_bytes().startswith(b"\x89PNG")
    assert f"flight {FLIGHTS}/{FLIGHTS}" in done.stderr
    assert "Goals:" in done.stdout and "ours / paper" in done.stdout


def test_reduced_comparison_sees_the_pulse_and_reports_missing_goals(
    tmp_path, quadcosim_here
) -> None:
    """In this process (the test above starts the real executable): what is asserted is the
    summary's content, not the process boundary."""
    done = quadcosim_here(
        *"compare --duration 9 --controllers pid,parallel".split(),
        *"--scenarios pulse-wind,figure8 --out".split(),
        str(tmp_path),
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    assert [(r["scenario"], r["controller"]) for r in summary["runs"]] == [
        ("pulse-wind", "pid"),
        ("pulse-wind", "parallel"),
        ("figure8", "pid"),
        ("figure8", "parallel"),
    ]
    pulse = summary["runs"][1]["metrics"]
    assert pulse["peak_deviation_m"] > 0.0
    goals = {g["goal"]: g for g in summary["goals"]}
    assert goals[paper.BEST_GOAL_TEXT]["met"] is None
    assert goals["parallel composite RMSE, model mismatch"]["met"] is None
    markdown = (tmp_path / "summary.md").read_text(encoding="utf-8")
    assert "not evaluated" in markdown
    assert f"| {pulse['peak_deviation_m']:.4f} | 0.127 |" in markdown
    assert {p.name for p in tmp_path.glob("*.png")} == set(FIGURE_FILES.values())


def test_summary_tables_show_the_measured_numbers() -> None:
    comparison = run_compare(["figure8", "mismatch"], ["pid", "parallel"], duration_s=0.3)
    assert isinstance(comparison, Comparison) and len(comparison.runs) == 4
    markdown = summary_markdown(comparison, {"cpu": "test"})
    lookup = comparison.metrics_lookup()
    nominal, mismatch = lookup[("figure8", "parallel")], lookup[("mismatch", "parallel")]
    degradation = (mismatch["rmse_m"] - nominal["rmse_m"]) / nominal["rmse_m"] * 100.0
    assert mismatch["degradation_pct"] == pytest.approx(degradation)
    row = (
        f"| (D) parallel PID-MPC | {nominal['rmse_m']:.4f} | 0.047 | "
        f"{mismatch['rmse_m']:.4f} | 0.063 | {degradation:.1f} % | 34.0 % |"
    )
    assert row in markdown


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("pid,lqr", "unknown controller 'lqr'"),
        ("pid,pid", "twice"),
        ("pid,,mpc", "list"),
    ],
)
def test_parse_names_rejects_bad_lists(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_names(text, CONTROLLERS, "controllers")


TIMING_ARRAYS = ("mpc_solve_ms", "controller_ms")
"""Wall-clock measurements in a record: different every run, on any path."""


def _files(folder) -> list[str]:
    return sorted(
        p.relative_to(folder).as_posix()
        for p in folder.rglob("*")
        if p.is_file() and not p.name.startswith(".")
    )


def test_the_pool_flies_exactly_what_the_serial_path_flies(tmp_path) -> None:
    flights = (["figure8", "pulse-wind"], ["pid", "mpc", "parallel"])
    serial = run_compare(*flights, duration_s=1.0, workers=1, out_dir=tmp_path / "serial")
    pool = run_compare(*flights, duration_s=1.0, workers=2, out_dir=tmp_path / "pool")
    assert [(r.scenario, r.controller) for r in pool.runs] == [
        (r.scenario, r.controller) for r in serial.runs
    ]
    for one, other in zip(serial.runs, pool.runs, strict=True):
        assert (other.status, other.steps, other.message) == (one.status, one.steps, one.message)
        for name in FLIGHT_METRICS:
            a, b = one.metrics[name], other.metrics[name]
            assert a == b or (math.isnan(a) and math.isnan(b)), (one.scenario, one.controller, name)
        for name in FlightRecord.array_names():
            if name not in TIMING_ARRAYS:
                assert np.array_equal(
                    getattr(one.record, name), getattr(other.record, name), equal_nan=True
                ), (one.scenario, one.controller, name)
    assert _files(tmp_path / "pool") == _files(tmp_path / "serial")
    for run in serial.runs:  # result.json names the same plant FMU: ours, however flown
        folder = f"runs/{run.scenario}/{run.controller}/result.json"
        plants = [
            json.loads((tmp_path / path / folder).read_text(encoding="utf-8"))["plant"]
            for path in ("serial", "pool")
        ]
        assert plants[0] == plants[1] and plants[0]["ours"] is True, plants
    assert set(FIGURE_FILES.values()) <= set(_files(tmp_path / "pool"))
    for folder in ("serial", "pool"):
        markdown = (tmp_path / folder / "summary.md").read_text(encoding="utf-8")
        listed = [
            line for line in markdown.splitlines() if line.startswith("- `") and ".png" in line
        ]
        assert listed == [f"- `{name}`" for name in FIGURE_FILES.values()]


@pytest.mark.parametrize("workers", [0, -1, 1.5, "2"])
def test_workers_must_be_a_whole_number_of_at_least_one(workers) -> None:
    with pytest.raises(InputError, match="workers"):
        run_compare(["hover"], ["pid"], duration_s=0.1, workers=workers)


def test_the_workers_flag_rejects_zero(tmp_path, quadcosim_here) -> None:
    done = quadcosim_here("compare", "--workers", "0", "--out", str(tmp_path))
    assert done.returncode == 2
    assert "--workers: expected a whole number >= 1, got '0'" in done.stderr


def hover_plan(flights: int) -> list[FlightSpec]:
    return [FlightSpec("hover/pid", prepare_scenario("hover"), "pid")] * flights


def test_a_dead_worker_is_a_setup_error() -> None:
    plan = hover_plan(16)  # the rest still flying at the first
    before = set(multiprocessing.active_children())

    def kill_the_workers(result) -> None:
        for child in set(multiprocessing.active_children()) - before:
            os.kill(child.pid, signal.SIGKILL)

    with pytest.raises(SetupError, match="worker process died while flying hover/pid"):
        fly_plan(plan, workers=2, on_run=kill_the_workers)


def test_no_worker_outlives_the_pool_when_the_parent_fails() -> None:
    plan = hover_plan(16)
    before, workers = set(multiprocessing.active_children()), []

    def fail(result) -> None:
        workers.extend(c for c in multiprocessing.active_children() if c not in before)
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        fly_plan(plan, workers=2, on_run=fail)
    assert len(workers) == 2
    for worker in workers:  # ended (joined, its exit code known) before fly_plan raised
        # not its sentinel: a fork server's worker reports its exit code on it and the pool's
        # join has read that; the fork server closes it only a moment later
        assert worker.exitcode is not None


def _plan_pairs() -> list[tuple[str, str]]:
    return [(s, c) for s in SCENARIOS for c in CONTROLLERS]


def _check_interrupted_comparison(out, done, reason: str) -> None:
    """What an interrupted pooled comparison leaves: exit code 130, every flight either flown
    (completed, or interrupted where it was) or listed missing, their files, the summary."""
    assert done.returncode == INTERRUPTED_EXIT_CODE, done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("quadcosim: interrupted: ") and "flights not flown" in last, last
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    flown = [(r["scenario"], r["controller"]) for r in summary["runs"]]
    missing = [(m["scenario"], m["controller"]) for m in summary["missing"]]
    assert sorted(flown + missing) == sorted(_plan_pairs())
    assert flown == [pair for pair in _plan_pairs() if pair in flown]  # the plan's order
    assert missing and f"{len(missing)} flights not flown" in last
    statuses = [r["status"] for r in summary["runs"]]
    assert statuses.count(COMPLETED) >= 1
    assert set(statuses) <= {COMPLETED, INTERRUPTED} and statuses.count(INTERRUPTED) <= 2
    for run in summary["runs"]:
        folder = out / "runs" / run["scenario"] / run["controller"]
        own = json.loads((folder / "result.json").read_text(encoding="utf-8"))
        assert (own["status"], own["steps"]) == (run["status"], run["steps"])
        rows = (folder / "trajectory.csv").read_text(encoding="utf-8").splitlines()
        assert len(rows) == 1 + run["steps"]
        if run["status"] == INTERRUPTED:
            assert 0 < run["steps"] < 2000 and run["message"].endswith(reason), run["message"]
    markdown = (out / "summary.md").read_text(encoding="utf-8")
    assert "Not flown (the comparison was interrupted)" in markdown


@pytest.mark.parametrize("signal_name", ["SIGINT", "SIGTERM"])
def test_an_interrupted_pool_keeps_what_was_flown(tmp_path, signal_name, interruptible) -> None:
    """A real signal, sent by the parent to itself as the second flight lands."""
    argv = ["compare", "--workers", "2", "--no-plots", "--out", str(tmp_path)]
    code = f"""
        import os, signal, sys
        from quadcosim.scenarios.output import progress_bar

        plain = progress_bar.ProgressBar.flight

        def flight(self, label):
            report = plain(self, label)
            if self.index == 2:
                os.kill(os.getpid(), signal.{signal_name})
            return report

        progress_bar.ProgressBar.flight = flight
        from quadcosim import cli

        sys.exit(cli.main({argv!r}))
        """
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=300,
        **interruptible,
    )
    reason = "signal SIGTERM" if signal_name == "SIGTERM" else "by the user"
    _check_interrupted_comparison(tmp_path, done, reason)


def test_ctrl_c_to_the_process_group_stops_every_worker_cleanly(tmp_path, interruptible) -> None:
    """Ctrl-C on a terminal reaches the parent and its workers at once."""
    command = [sys.executable, "-m", "quadcosim.cli", "compare", "--workers", "2"]
    command += ["--out", str(tmp_path)]
    with subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        **interruptible,
    ) as process:
        lines = []
        for line in process.stderr:
            lines.append(line)
            if f"flight  1/{FLIGHTS}" in line:
                os.killpg(process.pid, signal.SIGINT)
                break
        rest = process.stderr.read()
        process.wait(timeout=300)
        process.stdout.read()
    done = subprocess.CompletedProcess(command, process.returncode, "", "".join(lines) + rest)
    _check_interrupted_comparison(tmp_path, done, "by the user")
