"""A flight computer, as a scenario's [flight_computer] table or --flight-computer gives it:
the target processor, the plant's timing grid, where the MPC runs, the overrun policy.

`Deployment()` is `ideal`: zero compute time, every command acting at the instant its state
was sampled, the plant stepped once per control period as it always was. With any other target
the plant is stepped on the grid `grid_s` (the FMU's h_internal unless `resolution_s` is
finer) and each command acts at the first grid point at or after its modelled completion
(docs/scheduling.md).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from quadcosim.errors import InputError
from quadcosim.registry import FLIGHT_COMPUTER_NAMES, IDEAL_FLIGHT_COMPUTER, MPC_TASK_MODES
from quadcosim.timing.tasks import OVERRUN_POLICIES, SKIP
from quadcosim.toml_schema import is_toml_path
from quadcosim.units import NS_PER_S

INLINE, ASYNC = MPC_TASK_MODES
DEFAULT_GRID_S = 0.001
"""The plant FMU's internal step h_internal (fmu/integration.py DEFAULT_INTEGRATION_STEP_S):
the grid a flight computer's commands act on unless resolution_s is finer."""
MIN_RESOLUTION_S = 1e-5
"""The finest grid: our FMU's smallest h_internal."""


def to_ns(seconds: float) -> int:
    """A time [s] in whole nanoseconds (the scheduler's exact time)."""
    return round(seconds * NS_PER_S)


def is_whole_multiple(period_s: float, step_s: float) -> bool:
    """Whether period_s is a whole number (>= 1) of step_s, in whole nanoseconds."""
    period_ns, step_ns = to_ns(period_s), to_ns(step_s)
    return step_ns > 0 and period_ns >= step_ns and period_ns % step_ns == 0


@dataclass(frozen=True)
class Deployment:
    """Where the controller runs (module doc).

    target: a shipped name (registry.FLIGHT_COMPUTER_NAMES) or a target file's path;
    resolution_s: the plant's timing grid [s] (None: DEFAULT_GRID_S), at most DEFAULT_GRID_S;
    mpc: "inline" (the MPC inside the control task) or "async" (parallel and cascade: the MPC
    a task of its own at the lowest priority, its plan used when it completes);
    mpc_period_s: the async MPC's period [s] (None: the control period); overrun: the policy
    of every task (tasks.OVERRUN_POLICIES); attitude_period_s: the attitude task's period [s]
    (None: the control period), shorter than the control period for a fast inner loop (500
    Hz: 0.002), dividing it and a whole number of grid steps."""

    target: str = IDEAL_FLIGHT_COMPUTER
    resolution_s: float | None = None
    mpc: str = INLINE
    mpc_period_s: float | None = None
    overrun: str = SKIP
    attitude_period_s: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.target, str) or not self.target.strip():
            raise ValueError(f"target must name a flight computer, got {self.target!r}")
        if self.mpc not in MPC_TASK_MODES:
            raise ValueError(f"mpc must be one of {', '.join(MPC_TASK_MODES)}, got {self.mpc!r}")
        if self.overrun not in OVERRUN_POLICIES:
            raise ValueError(
                f"overrun must be one of {', '.join(OVERRUN_POLICIES)}, got {self.overrun!r}"
            )
        resolution = self.resolution_s
        if resolution is not None and not MIN_RESOLUTION_S <= resolution <= DEFAULT_GRID_S:
            raise ValueError(
                f"resolution_s must be within [{MIN_RESOLUTION_S:g}, {DEFAULT_GRID_S:g}] s, "
                f"got {resolution!r}"
            )
        if self.mpc_period_s is not None:
            if self.mpc != ASYNC:
                raise ValueError(
                    f"mpc_period_s is the async MPC's period; it needs mpc = {ASYNC!r}, "
                    f"got {self.mpc_period_s!r}"
                )
            if not (math.isfinite(self.mpc_period_s) and self.mpc_period_s > 0.0):
                raise ValueError(f"mpc_period_s must be > 0 s, got {self.mpc_period_s!r}")
        attitude = self.attitude_period_s
        if attitude is not None and not (math.isfinite(attitude) and attitude > 0.0):
            raise ValueError(f"attitude_period_s must be > 0 s, got {attitude!r}")

    @property
    def ideal(self) -> bool:
        """Zero compute time: the flight is today's, bit for bit."""
        return self.target == IDEAL_FLIGHT_COMPUTER

    @property
    def grid_s(self) -> float:
        """The plant's communication step under this computer [s] (a target's; see
        plant_step_s for the step a flight uses)."""
        return DEFAULT_GRID_S if self.resolution_s is None else self.resolution_s

    def plant_step_s(self, control_period_s: float) -> float:
        """The plant's fixed communication step [s]: the control period when ideal, else the
        grid."""
        return control_period_s if self.ideal else self.grid_s

    def attitude_period_ns(self) -> int | None:
        """The fast attitude task's period [ns] (None: the control period's)."""
        return None if self.attitude_period_s is None else to_ns(self.attitude_period_s)

    def mpc_period_steps(self, control_period_s: float) -> int:
        """The async MPC's period in control periods (1 unless mpc_period_s says otherwise)."""
        if self.mpc_period_s is None:
            return 1
        return to_ns(self.mpc_period_s) // to_ns(control_period_s)

    def problem(self, control_period_s: float) -> tuple[str, str, float] | None:
        """(key, rule, value) of the first setting that does not fit a control period [s], or
        None: the grid must divide the control period, the async MPC's period be a whole
        number of control periods."""
        if not self.ideal and not is_whole_multiple(control_period_s, self.grid_s):
            return (
                "resolution_s",
                f"(the plant's grid, {self.grid_s:g} s) must divide the control period "
                f"control_period_s = {control_period_s:g} s",
                self.grid_s,
            )
        attitude = self.attitude_period_s
        if attitude is not None:
            if not is_whole_multiple(control_period_s, attitude):
                return (
                    "attitude_period_s",
                    f"must divide the control period control_period_s = {control_period_s:g} s",
                    attitude,
                )
            if not is_whole_multiple(attitude, self.grid_s):
                return (
                    "attitude_period_s",
                    f"must be a whole number of the plant's grid steps of {self.grid_s:g} s "
                    "(resolution_s)",
                    attitude,
                )
        if self.mpc_period_s is not None and not is_whole_multiple(
            self.mpc_period_s, control_period_s
        ):
            return (
                "mpc_period_s",
                f"must be a whole number of control periods control_period_s = "
                f"{control_period_s:g} s",
                self.mpc_period_s,
            )
        return None


def flight_computer_target(target: str | os.PathLike[str], folder: Path | None = None) -> str:
    """A target as a Deployment holds it: a shipped name as it is, a target file's path
    absolute (a relative one resolved against `folder`, default the current one); InputError
    for a name that is not shipped, listing those that are."""
    text = os.fspath(target)
    if isinstance(target, os.PathLike) or is_toml_path(text):
        path = (folder or Path.cwd()) / Path(text).expanduser()
        if not path.is_file():
            raise InputError(f"flight computer {text!r}: names no file ({path})")
        return str(path)
    if text not in FLIGHT_COMPUTER_NAMES:
        raise InputError(
            f"unknown flight computer {text!r}: must be one of "
            f"{', '.join(FLIGHT_COMPUTER_NAMES)} or a target file's path"
        )
    return text
