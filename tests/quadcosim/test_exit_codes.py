"""The command's exit codes (README, "Exit codes"): 0 completed, 1 a bug with its traceback,
2 bad input or environment in one line, 3 the flight failed with partial results, 130
interrupted."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import textwrap

import pytest

from quadcosim import cli
from quadcosim.errors import (
    BAD_INPUT_EXIT_CODE,
    FLIGHT_FAILED_EXIT_CODE,
    INTERRUPTED_EXIT_CODE,
    QuadcosimError,
)
from quadcosim.scenarios.flight.compiled_flight import CHUNK_STEPS

HOVER_RUN = ["run", "--scenario", "hover", "--controller", "pid", "--duration", "0.2", "--no-plots"]
"""--no-plots here and in the failed flight's run: these tests are about the exit code and the
result; drawing the figures (~1 CPU-s a run) is tested, exit code included, in
tests/scenarios/experiments/test_run_cli.py."""
DIVERGING_SCENARIO = """\
duration_s = 1.0
control_period_s = 0.01
[trajectory]
kind = "hover"
[[disturbance]]
kind = "constant"
force_n = [0.0, 0.0, 1000.0]
"""


def _python(code: str, timeout_s: float = 120.0, **popen) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        **popen,
    )


def test_completed_is_0(tmp_path, capsys) -> None:
    assert cli.main([*HOVER_RUN, "--out", str(tmp_path)]) == 0
    assert json.loads((tmp_path / "result.json").read_text())["status"] == "completed"


def test_version_is_0_on_stdout(capsys) -> None:
    """--version (looked up only when asked) prints the installed version, like argparse's."""
    import quadcosim

    with pytest.raises(SystemExit) as exited:
        cli.main(["--version"])
    assert exited.value.code == 0
    assert capsys.readouterr().out == f"quadcosim {quadcosim.__version__}\n"


def test_a_bug_is_1_with_its_traceback(tmp_path) -> None:
    done = _python(
        f"""
        import sys
        from quadcosim import cli
        from quadcosim.scenarios.experiments import run

        def broken(*args, **kwargs):
            return {{}}["no such key"]  # a bug in our code, not the user's input

        run.run_and_write = broken
        sys.exit(cli.main({[*HOVER_RUN, "--out", str(tmp_path)]!r}))
        """
    )
    assert done.returncode == 1
    assert "Traceback" in done.stderr and "KeyError: 'no such key'" in done.stderr


def test_bad_input_is_2_in_one_line(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("duration_s = 1.0\n", encoding="utf-8")
    code = cli.main(["run", "--scenario", str(bad), "--controller", "pid", "--out", str(tmp_path)])
    assert code == BAD_INPUT_EXIT_CODE
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and str(bad) in lines[0] and "control_period_s" in lines[0]


def test_a_bad_flag_value_is_2_in_one_line(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as stopped:
        cli.main(["run", "--scenario", "hover", "--controller", "lqr", "--out", str(tmp_path)])
    assert stopped.value.code == BAD_INPUT_EXIT_CODE
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and "invalid choice: 'lqr'" in lines[0]


def test_a_port_in_use_is_2_in_one_line() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        done = subprocess.run(
            [sys.executable, "-m", "quadcosim.cli", "controller", "--controller", "pid"]
            + ["--listen", f"127.0.0.1:{port}"],
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert done.returncode == BAD_INPUT_EXIT_CODE
    errors = [line for line in done.stderr.splitlines() if line.startswith("quadcosim: error:")]
    assert len(errors) == 1 and f"127.0.0.1:{port}" in errors[0]
    assert "Traceback" not in done.stderr


def test_a_failed_flight_is_3_with_its_partial_results(tmp_path, capsys) -> None:
    scenario = tmp_path / "diverging.toml"
    scenario.write_text(DIVERGING_SCENARIO, encoding="utf-8")
    out = tmp_path / "out"
    argv = ["run", "--scenario", str(scenario), "--controller", "pid", "--no-plots"]
    code = cli.main([*argv, "--out", str(out)])
    assert code == FLIGHT_FAILED_EXIT_CODE
    errors = capsys.readouterr().err.splitlines()
    assert len(errors) == 1 and "flight diverged at step" in errors[0] and str(out) in errors[0]
    assert "divergence_error_m = 10 m" in errors[0]
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "diverged" and 0 < result["steps"] < 100


@pytest.mark.parametrize(
    ("signal_name", "step", "at"),
    [("SIGINT", "python", 50), ("SIGTERM", "python", 50), ("SIGINT", "compiled", CHUNK_STEPS)],
)
def test_an_interrupt_is_130_and_keeps_what_was_flown(
    tmp_path, signal_name, step, at, interruptible
) -> None:
    """A real signal, sent by the process to itself 50 steps into the flight: the Python step
    stops there, the compiled step at the end of its chunk."""
    argv = ["run", "--scenario", "figure8", "--controller", "pid", "--out", str(tmp_path)]
    argv += ["--step", step]
    done = _python(
        f"""
        import os, signal, sys
        from quadcosim.scenarios.output import progress_bar

        plain = progress_bar.ProgressBar.flight

        def flight(self, label):
            report = plain(self, label)

            def interrupting(step, steps):
                if step >= 50:
                    os.kill(os.getpid(), signal.{signal_name})
                report(step, steps)

            return interrupting

        progress_bar.ProgressBar.flight = flight
        from quadcosim import cli

        sys.exit(cli.main({argv!r}))
        """,
        **interruptible,
    )
    assert done.returncode == INTERRUPTED_EXIT_CODE, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith(f"quadcosim: interrupted: flight interrupted at step {at}"), last
    result = json.loads((tmp_path / "result.json").read_text())
    assert (result["status"], result["steps"]) == ("interrupted", at)
    assert (signal_name == "SIGTERM") == ("SIGTERM" in result["message"])
    rows = (tmp_path / "trajectory.csv").read_text().splitlines()
    assert len(rows) == 1 + at


def test_every_error_of_ours_has_one_base() -> None:
    from quadcosim.controller.mpc import MpcSolveError
    from quadcosim.fmu.build import FmuBuildError
    from quadcosim.fmu.plant import PlantError
    from quadcosim.scenarios.flight.simulate import FlightAborted
    from quadcosim.scenarios.spec.scenario import ScenarioError

    for error in (MpcSolveError, FmuBuildError, PlantError, ScenarioError, FlightAborted):
        assert issubclass(error, QuadcosimError)
    assert FlightAborted.exit_code == MpcSolveError.exit_code == FLIGHT_FAILED_EXIT_CODE
    assert ScenarioError.exit_code == PlantError.exit_code == BAD_INPUT_EXIT_CODE
    assert issubclass(ScenarioError, ValueError)
