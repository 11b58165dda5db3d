"""A command that stops at a bad input, or only prints its help, loads none of the heavy analysis
stack: `campaign run` of a missing file, `run --scenario nope` and `compare --help` start
without scipy, pyarrow, dask or SALib (together about 1 s of CPU to import here), and
`campaign run` without fmpy either (the plant loads when flights are about to fly); the control,
the same process then computing a CI and a flights table's schema, loads scipy and pyarrow."""

import json
import subprocess
import sys

import pytest

ANALYSIS_STACK = ("SALib", "dask", "distributed", "pyarrow", "scipy")

START = """
import json, sys
from quadcosim import cli

try:
    code = cli.main({argv!r})
except SystemExit as stop:
    code = stop.code
loaded = sorted(m for m in {stack!r} if m in sys.modules)
if {control!r}:
    import numpy as np
    from quadcosim.scenarios.campaign.estimates import bootstrap_ci
    from quadcosim.scenarios.campaign.journal import arrow_schema
    from quadcosim.scenarios.campaign.rows import row_columns

    assert bootstrap_ci([1.0, 2.0, 4.0], np.median) is not None
    arrow_schema(row_columns(()))
    loaded = sorted(m for m in {stack!r} if m in sys.modules)
print(json.dumps([code, loaded]))
"""


def _start(
    argv: list[str], stack: tuple[str, ...] = ANALYSIS_STACK, control: bool = False
) -> tuple[int, list[str]]:
    """(exit code, which modules of `stack` the process loaded) of `quadcosim argv`."""
    code = START.format(argv=argv, stack=stack, control=control)
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    exit_code, loaded = json.loads(done.stdout.splitlines()[-1])
    return exit_code, loaded


@pytest.mark.parametrize(
    ("argv", "stack", "expected_exit"),
    [
        (
            ["campaign", "run", "{tmp}/missing.toml", "--out", "{tmp}/out"],
            (*ANALYSIS_STACK, "fmpy"),
            2,
        ),
        (
            ["run", "--scenario", "nope", "--controller", "pid", "--out", "{tmp}/out"],
            ANALYSIS_STACK,
            2,
        ),
        (["compare", "--help"], ANALYSIS_STACK, 0),
    ],
    ids=["campaign-run-missing-file", "run-unknown-scenario", "compare-help"],
)
def test_a_command_stopped_by_bad_input_loads_no_analysis_stack(
    tmp_path, argv, stack, expected_exit
):
    argv = [part.format(tmp=tmp_path) for part in argv]
    assert _start(argv, stack) == (expected_exit, [])


def test_a_ci_and_a_flights_schema_load_scipy_and_pyarrow_the_control(tmp_path):
    argv = ["campaign", "run", f"{tmp_path}/missing.toml", "--out", f"{tmp_path}/out"]
    exit_code, loaded = _start(argv, control=True)
    assert exit_code == 2
    assert {"pyarrow", "scipy"} <= set(loaded)
