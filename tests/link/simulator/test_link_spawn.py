"""Ending a spawned process: wait_for_exit wakes when the child exits, and times out on one
that does not."""

import subprocess
import sys

import pytest

from quadcosim.link.simulator.spawn import wait_for_exit

NEVER_S = 60.0
"""Longer than any exit takes here, however busy the machine: the wait must end by the exit."""


def test_the_wait_ends_with_the_exit_and_gives_its_code():
    child = subprocess.Popen([sys.executable, "-c", "import sys; sys.exit(3)"])
    assert wait_for_exit(child, NEVER_S) == 3
    assert child.returncode == 3  # reaped, as Popen.wait leaves it


def test_a_child_that_does_not_exit_times_out_and_is_left_running():
    """The control: a child blocked on its stdin never exits by itself, so the wait must time
    out (on any machine), the child alive until its stdin closes."""
    child = subprocess.Popen(
        [sys.executable, "-c", "import sys; sys.stdin.read()"], stdin=subprocess.PIPE
    )
    try:
        with pytest.raises(subprocess.TimeoutExpired):
            wait_for_exit(child, 0.05)
        assert child.poll() is None
    finally:
        child.stdin.close()
    assert wait_for_exit(child, NEVER_S) == 0
