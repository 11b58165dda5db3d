"""Fixtures every test folder shares."""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import signal
import sys
from pathlib import Path

import pytest

from quadcosim.cache import CACHE_ENV_VAR
from quadcosim.threads import limit_blas_threads

# The tests fly in this process as the product flies in its own: with one BLAS thread (a second
# spins on the other core, where the other test worker runs; measured: the controller tests'
# CPU time -37 %). Children inherit it; a test of the product's own limit removes it.
limit_blas_threads()

# The tools under tools/ import their shared module (marked_blocks.py) as a script's sibling; the
# tests load them by path (tests/tools, results_tool), so tools/ goes on sys.path as
# `python tools/NAME.py` puts it, whichever folders a run collects.
TOOLS = str(Path(__file__).resolve().parents[1] / "tools")
if TOOLS not in sys.path:
    sys.path.insert(0, TOOLS)


def _restore_default_sigint() -> None:
    """In the child, before exec: SIGINT back to its default disposition. A suite started with
    SIGINT ignored (`nohup`, a background job, some CI runners) would otherwise hand SIG_IGN on
    to the child, whose Python then installs no KeyboardInterrupt handler and never sees the
    interrupt the test sends."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def interruptible() -> dict:
    """Keyword arguments for subprocess.run/Popen of a child that a test interrupts with
    SIGINT: the child starts with SIGINT's default disposition, whatever the suite's own."""
    return {"preexec_fn": _restore_default_sigint}


@dataclasses.dataclass(frozen=True)
class CliRun:
    """What one `quadcosim` command did: its exit code and what it printed."""

    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def quadcosim_here(capsys):
    """run(*args) -> CliRun: the `quadcosim` command line run in this process, through the
    entry point the console script calls (cli.main), argparse's own exits included. For the
    tests of what a command prints and exits with; each command keeps one test that starts the
    real executable."""
    from quadcosim import cli

    def run(*args: str) -> CliRun:
        capsys.readouterr()
        try:
            code = cli.main([str(arg) for arg in args])
        except SystemExit as stopped:
            code = stopped.code if isinstance(stopped.code, int) else 1
        printed = capsys.readouterr()
        return CliRun(code, printed.out, printed.err)

    return run


@pytest.fixture(autouse=True)
def _working_directory_kept():
    """Every test leaves the working directory where it found it (a test or a library that
    changes it and stays, as fmpy did after a failed load, makes later tests and the
    subprocesses they start resolve paths and imports elsewhere)."""
    before = os.getcwd()
    yield
    after = os.getcwd()
    if after != before:
        os.chdir(before)
        pytest.fail(f"the test left the working directory in {after} (it was {before})")


SUITE_CACHE_DIR = os.environ.get(CACHE_ENV_VAR)
"""The cache the suite was started with, where `quadcosim firmware build` put the SITL (read at
collection: the FMU tests point $QUADCOSIM_CACHE_DIR at a temporary cache for the rest of their
worker's session, which made the firmware tests skip, and fail under CI, after them)."""


@pytest.fixture(scope="module")
def firmware():
    """The built lockstep SITL, found in the suite's cache (module-wide, the cache pointed
    there); skips with the reason when it is not built, fails under CI (.ci/run builds it)."""
    from quadcosim.link.firmware.sitl_build import FirmwareBuildError, cached_build

    with pytest.MonkeyPatch.context() as patch:
        if SUITE_CACHE_DIR is None:
            patch.delenv(CACHE_ENV_VAR, raising=False)
        else:
            patch.setenv(CACHE_ENV_VAR, SUITE_CACHE_DIR)
        try:
            build = cached_build()
        except FirmwareBuildError as missing:
            if os.environ.get("CI"):
                pytest.fail(f"{missing}; under CI .ci/run builds it before the suite")
            pytest.skip(str(missing))
        yield build


@pytest.fixture(scope="session")
def results_tool():
    """tools/results.py (the pinned compare table, its tolerance, `moved`), loaded as a module."""
    path = Path(TOOLS) / "results.py"
    spec = importlib.util.spec_from_file_location("results_tool", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
