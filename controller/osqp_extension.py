"""The C extension solver under a set-up osqp.OSQP, which the MPC's per-step calls use."""

from __future__ import annotations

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
