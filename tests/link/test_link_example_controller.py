"""examples/pymavlink_flight_controller.py, written only against docs/mavlink.md, flies the
figure-8 through `quadcosim sim` in lockstep and real time: proof that the contract suffices."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

from quadcosim.cli import main

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "pymavlink_flight_controller.py"
ALLOWED_IMPORTS = {"argparse", "math", "select", "signal", "socket", "sys", "time", "numpy"}
RMSE_BOUND_M = 0.15
"""Its figure-8 RMSE is about 0.09 m over 5 s (most of it the catch-up from hover)."""


@pytest.fixture()
def example():
    process = subprocess.Popen(
        [sys.executable, str(EXAMPLE), "--listen", "127.0.0.1:0"],
        stdout=subprocess.PIPE,
        text=True,
    )
    line = process.stdout.readline()
    assert line.startswith("listening on "), line
    yield process, line.split()[-1]
    process.terminate()
    process.wait(timeout=10)
    process.stdout.close()


def test_the_example_imports_pymavlink_and_numpy_only():
    tree = ast.parse(EXAMPLE.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module.split(".")[0])
    assert names - {"__future__", "pymavlink"} <= ALLOWED_IMPORTS, names


def _sim(endpoint, out, transport, duration_s):
    code = main(
        [
            *"sim --scenario figure8 --no-plots --duration".split(),
            str(duration_s),
            "--transport",
            transport,
            "--controller-endpoint",
            endpoint,
            "--out",
            str(out),
        ]
    )
    return code, json.loads((out / "result.json").read_text())


def test_the_example_flies_two_lockstep_flights_in_a_row(example, tmp_path, capsys):
    process, endpoint = example
    for flight in range(2):
        code, result = _sim(endpoint, tmp_path / f"run{flight}", "lockstep", 5.0)
        assert code == 0 and result["status"] == "completed" and result["steps"] == 500
        assert result["metrics"]["rmse_m"] < RMSE_BOUND_M
        # it has no MPC and reports no solve: the summary shows no trigger rate
        (rate,) = [line for line in capsys.readouterr().out.splitlines() if "mpc_trigger" in line]
        assert rate.split()[1:] == ["n/a"], rate
        link = json.loads((tmp_path / f"run{flight}" / "link.json").read_text())
        assert link["session"]["result"] == "MAV_RESULT_ACCEPTED" and link["session"]["ended"]
        assert link["packets"]["lost"] == 0 and link["internals_missing"] == 0
    assert process.poll() is None


@pytest.mark.realtime
def test_the_example_flies_in_real_time(example, tmp_path):
    _, endpoint = example
    code, result = _sim(endpoint, tmp_path / "rt", "realtime", 3.0)
    assert code == 0 and result["status"] == "completed"
    # real time on a shared machine: a few late answers are held, the tracking stays close
    assert result["metrics"]["rmse_m"] < 1.5 * RMSE_BOUND_M
    link = json.loads((tmp_path / "rt" / "link.json").read_text())
    assert link["session"]["mode"] == "realtime"
    # Its answers come from a Python process woken per datagram: ~2 % miss their deadline on
    # an idle machine, a third to a half with both cores busy (bench/loaded_suite.sh), so no
    # bound on misses; the answers themselves do come (late ones are held a step).
    after_hold = result["steps"] - 1
    answered = link["state_to_actuator_latency_ms"]["count"]
    assert answered + link["packets"]["lost"] == after_hold and answered >= after_hold // 2
