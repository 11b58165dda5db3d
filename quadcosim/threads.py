"""One BLAS thread in every process that flies, and how many such processes this one may run.

numpy's OpenBLAS starts worker threads that spin on the other cores; on a small machine they
take the core the simulator, the controller process or a campaign worker needs (measured on 2
cores: the MPC set-up went 82 -> 4 ms with one thread, MPC flights got 1.3-1.6x faster). The
flight's matrices are small, so a second BLAS thread never pays for itself.

`limit_blas_threads()` runs first in every command (quadcosim/cli.py) and in the benchmarks: it
sets the environment before numpy loads (inherited by every child process) and, when numpy is
already loaded, limits its pools at run time with threadpoolctl.
"""

from __future__ import annotations

import os
import sys

BLAS_THREADS = 1
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""Read by OpenBLAS, OpenMP and MKL when they load; a value the user set is kept."""


def limit_blas_threads() -> None:
    """At most BLAS_THREADS threads in this process's BLAS and in its children's."""
    for name in THREAD_VARIABLES:
        os.environ.setdefault(name, str(BLAS_THREADS))
    if "numpy" in sys.modules:  # loaded before us: its pool already started
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=BLAS_THREADS, user_api="blas")


def blas_threads() -> dict[str, int]:
    """The thread count of every BLAS library loaded in this process, by its name."""
    from threadpoolctl import threadpool_info

    return {
        info["internal_api"]: info["num_threads"]
        for info in threadpool_info()
        if info.get("user_api") == "blas"
    }


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity; os.cpu_count() elsewhere): the
    default number of workers of `compare` and of a campaign's local pool."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)
