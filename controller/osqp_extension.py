"""The C extension solver under a set-up osqp.OSQP, which the MPC's per-step calls use."""

from __future__ import annotations

import ctypes
import importlib
import sys
from collections.abc import Callable
from typing import Any

import osqp


def extension_solver(solver: osqp.OSQP) -> Any:
    """The extension solver under a set-up osqp.OSQP (osqp 1.x: its `_solver`).

    OSQP's Python wrapper costs ~20 µs per step on top of the C solve: update() clips and
    caches its arguments, solve() copies every info field into a SimpleNamespace. The extension
    object takes q (float64, n) and solves directly; its `info` and `solution` are the same
    objects the wrapper reads. Checked here, so a future osqp that moves it fails at setup with
    a clear message instead of mid-flight.
    """
    extension = getattr(solver, "_solver", None)
    needed = ("update_data_vec", "solve", "info", "solution")
    if extension is None or not all(hasattr(extension, name) for name in needed):
        raise RuntimeError(
            f"osqp {osqp.__version__}: the set-up OSQP object has no extension solver with "
            f"{', '.join(needed)}; quadcosim.controller.mpc expects osqp 1.x"
        )
    return extension


def interrupt_flag() -> Callable[[], int]:
    """OSQP's SIGINT flag (nonzero once a Ctrl-C reached its handler in the last solve).

    OSQP installs its own SIGINT handler for each solve and puts the caller's back after it,
    so a Ctrl-C during a solve never reaches Python's handler. A solve it arrives in ends with
    status 'interrupted' only when the solver checks the flag again; one that lands after the
    last check (a converging solve) leaves the status 'solved', and Python never hears of it
    (a campaign flew on). The flag stays set until the next solve starts: read after each
    solve it catches every Ctrl-C. It is OSQP's exported C function osqp_is_interrupted; an
    osqp without it answers 0 here (then only the status tells).
    """
    extension = sys.modules.get("osqp.ext_builtin") or importlib.import_module("osqp.ext_builtin")
    try:
        flag = ctypes.CDLL(extension.__file__).osqp_is_interrupted
    except (OSError, AttributeError):
        return lambda: 0
    flag.argtypes, flag.restype = [], ctypes.c_int
    return flag
