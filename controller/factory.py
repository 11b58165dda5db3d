"""Build any of the four controllers by name."""

from __future__ import annotations

from quadcosim.contract import Controller
from quadcosim.controller.cascade import CascadeController
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.fuzzy_table import FuzzyTable, needed_by
from quadcosim.controller.mpc_controller import MpcController
from quadcosim.controller.parallel import ParallelController
from quadcosim.controller.pid_controller import PidController
from quadcosim.errors import InputError
from quadcosim.registry import CONTROLLER_NAMES


def make_controller(
    name: str, config: ControllerConfig | None = None, fuzzy: FuzzyTable | None = None
) -> Controller:
    """A fresh controller: 'pid' (A), 'mpc' (B), 'cascade' (C) or 'parallel' (D).

    fuzzy: the fuzzy table for the controllers that use one (default: the cached table)."""
    config = config or ControllerConfig()
    if name not in CONTROLLER_NAMES:
        raise InputError(
            f"unknown controller {name!r}; choose one of {', '.join(CONTROLLER_NAMES)}"
        )
    if name == "mpc":
        return MpcController(config)
    if name == "cascade":
        return CascadeController(config)
    if not needed_by(name, config.fuzzy_adaptive):
        fuzzy = None
    elif fuzzy is None:
        fuzzy = FuzzyTable.load_or_build()
    if name == "pid":
        return PidController(config, fuzzy)
    return ParallelController(config, fuzzy)
