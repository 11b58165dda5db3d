"""A slower machine emulated on this one: a Linux cgroup whose CPU quota makes the yardstick loop,
run on every core at once, take as long as on a reference machine.

The quota is the cgroup's CPU time per scheduling period, shared by everything inside it: with
`fraction` of one CPU per period, two loops side by side each get fraction / 2 of a core, one
loop alone gets all of it (up to a whole core). So the group has the reference machine's total
compute, but a phase that keeps one core busy runs up to `cores`× faster than it would there
(the emulation is optimistic for serial phases; the benchmark states both loop times measured
inside). Needs write access to the cgroup file system (root, or a delegated group): cgroup v2's
cpu.max or v1's cpu.cfs_quota_us.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

from bench_results import PYTHON_LOOP, PYTHON_LOOP_RUNS

CGROUP_ROOT = Path("/sys/fs/cgroup")
PERIOD_US = 5_000
"""The quota's scheduling period [µs]: short, so a throttled process waits at most a few ms at a
time (as on a slow CPU, not in 100 ms bursts); the kernel's minimum quota is 1 ms."""
MIN_QUOTA_US = 1_000


class QuotaUnavailable(RuntimeError):
    """This machine cannot emulate a slower one (no writable cgroup CPU controller)."""


def _controller_dir() -> tuple[Path, str]:
    """The directory new groups go in and the cgroup version ("v1" or "v2")."""
    v1 = CGROUP_ROOT / "cpu"
    if (v1 / "cpu.cfs_quota_us").exists():
        return v1, "v1"
    if (CGROUP_ROOT / "cgroup.controllers").exists():
        return CGROUP_ROOT, "v2"
    raise QuotaUnavailable(f"no cgroup CPU controller under {CGROUP_ROOT}")


def _set_quota(group: Path, version: str, quota_us: int) -> None:
    """Give the group quota_us of CPU time per PERIOD_US."""
    if version == "v1":
        (group / "cpu.cfs_period_us").write_text(str(PERIOD_US))
        (group / "cpu.cfs_quota_us").write_text(str(quota_us))
    else:
        (group / "cpu.max").write_text(f"{quota_us} {PERIOD_US}")


@contextlib.contextmanager
def cpu_quota_group(cpus: float) -> Iterator[Path]:
    """A fresh cgroup limited to `cpus` CPUs' worth of time [CPUs, > 0]; yields the file a
    process writes its pid to (to join the group); removed afterwards."""
    quota_us = round(cpus * PERIOD_US)
    if quota_us < MIN_QUOTA_US:
        raise QuotaUnavailable(
            f"a quota of {cpus:.3f} CPUs is {quota_us} µs per {PERIOD_US} µs period, below "
            f"the kernel's {MIN_QUOTA_US} µs"
        )
    parent, version = _controller_dir()
    group = parent / f"quadcosim-bench-{os.getpid()}"
    try:
        group.mkdir()
        _set_quota(group, version, quota_us)
    except OSError as error:
        with contextlib.suppress(OSError):
            group.rmdir()
        raise QuotaUnavailable(f"cannot set a CPU quota in {group}: {error}") from error
    try:
        yield group / ("tasks" if version == "v1" else "cgroup.procs")
    finally:
        with contextlib.suppress(OSError):
            group.rmdir()


def joining(members: Path) -> dict:
    """subprocess keyword arguments that start the child inside the group of `members`."""

    def join() -> None:
        members.write_text(str(os.getpid()))

    return {"preexec_fn": join}


def loop_s(members: Path | None, side_by_side: int) -> float:
    """The yardstick with `side_by_side` copies running at once, inside the group of `members`
    (None: unlimited) [s]: the best of PYTHON_LOOP_RUNS rounds of the slowest copy."""
    rounds = []
    for _ in range(PYTHON_LOOP_RUNS):
        copies = [
            subprocess.Popen(
                [sys.executable, "-c", PYTHON_LOOP],
                stdout=subprocess.PIPE,
                text=True,
                **(joining(members) if members else {}),
            )
            for _ in range(side_by_side)
        ]
        rounds.append(max(float(copy.communicate()[0]) for copy in copies))
    return min(rounds)


def cpus_for(reference_loop_s: float, cores: int, loop_per_cpu_s: float) -> float:
    """The quota [CPUs] under which `cores` yardstick loops side by side each take
    reference_loop_s, given that one loop with a whole CPU to itself takes loop_per_cpu_s
    (measured alone unlimited, or inferred from a run under a quota: its loop time × its CPUs /
    loops at once), at most every core."""
    return min(float(cores), cores * loop_per_cpu_s / reference_loop_s)
