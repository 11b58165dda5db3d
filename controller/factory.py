"""Build any of the controllers by name: the paper's four and the three offset-free ones."""

from __future__ import annotations

from quadcosim.contract import Controller
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.fuzzy_table import FuzzyTable, needed_by
from quadcosim.errors import InputError
from quadcosim.registry import ALL_CONTROLLER_NAMES, OFFSET_FREE_SUFFIX


def make_controller(
    name: str, config: ControllerConfig | None = None, fuzzy: FuzzyTable | None = None
) -> Controller:
    """A fresh controller: 'pid' (A), 'mpc' (B), 'cascade' (C) or 'parallel' (D), or the
    offset-free 'mpc-of', 'cascade-of', 'parallel-of' (docs/controllers.md).

    fuzzy: the fuzzy table for the controllers that use one (default: the cached table)."""
    config = config or ControllerConfig()
    if name not in ALL_CONTROLLER_NAMES:
        raise InputError(
            f"unknown controller {name!r}; choose one of {', '.join(ALL_CONTROLLER_NAMES)}"
        )
    offset_free = name.endswith(OFFSET_FREE_SUFFIX)
    base = name.removesuffix(OFFSET_FREE_SUFFIX)
    # Each controller's module is imported when it is built: a process that flies one
    # controller (e.g. `quadcosim controller --controller pid`) loads only what that one needs
    # (the MPC's scipy.linalg and OSQP cost a PID process about a third of its start-up).
    if base == "mpc":
        from quadcosim.controller.mpc_controller import MpcController

        return MpcController(config, offset_free)
    if base == "cascade":
        from quadcosim.controller.cascade import CascadeController

        return CascadeController(config, offset_free)
    if not needed_by(base, config.fuzzy_adaptive):
        fuzzy = None
    elif fuzzy is None:
        fuzzy = FuzzyTable.load_or_build()
    if base == "pid":
        from quadcosim.controller.pid_controller import PidController

        return PidController(config, fuzzy)
    from quadcosim.controller.parallel import ParallelController

    return ParallelController(config, fuzzy, offset_free)
