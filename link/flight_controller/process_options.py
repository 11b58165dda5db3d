"""The controller process's outside: how to run it (ControllerProcessOptions) and the lines it
announces itself with. Light on purpose (no pymavlink, no numpy): the command line shows these
defaults and the simulator side spawns the process without loading the controller."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from quadcosim.controller.config import ControllerConfig
from quadcosim.errors import InputError
from quadcosim.link.wire.udp import Address
from quadcosim.registry import COMPILED_STEP, STEP_IMPLEMENTATIONS
from quadcosim.units import NS_PER_S

if TYPE_CHECKING:  # a flight computer's modules load only where one is given (config_json)
    from quadcosim.timing.deployment import Deployment

DEFAULT_STATE_TIMEOUT_S = 0.5
DEFAULT_SPIN_S = 0.002
SPIN_LEAD_S = 0.001
"""Real time: the controller blocks until this long before its next state (or held answer) is
due, then busy-polls (docs/link.md, section 10)."""
READY_PREFIX = "quadcosim controller: listening on "
"""The process's first line on stdout, followed by HOST:PORT, once its socket is bound."""
SUMMARY_PREFIX = "quadcosim controller: summary "
"""Its last line on stderr at exit, followed by its counters as JSON."""


@dataclass(frozen=True)
class ControllerProcessOptions:
    """How to run the controller process.

    controller: pid | mpc | cascade | parallel; listen / connect: where to wait for the
    simulator, or where to reach it (exactly one; controller_process.py); signing_key:
    32-byte key file or None; lockstep: set the LOCKSTEP flag in HIL_ACTUATOR_CONTROLS;
    state_timeout_s: failsafe after this long without ODOMETRY [s]; spin_s: busy-poll this
    long before blocking [s] (in a real-time flight from SPIN_LEAD_S before the next state is
    due); exit_with_parent: stop when the parent process goes away (for a
    spawned controller); flight_computer: the modelled flight computer its tasks run on
    (docs/scheduling.md; None: ideal, the controller answers each state at once); step: how
    its steps run (registry.STEP_IMPLEMENTATIONS, `--step`): compiled (the default: the pid
    and parallel controllers' C twins, controller/compiled_stepper.py) or python.
    """

    controller: str
    listen: Address | None = None
    connect: Address | None = None
    signing_key: Path | None = None
    lockstep: bool = False
    state_timeout_s: float = DEFAULT_STATE_TIMEOUT_S
    spin_s: float = DEFAULT_SPIN_S
    config: ControllerConfig = field(default_factory=ControllerConfig)
    tlog_path: Path | None = None
    exit_with_parent: bool = False
    flight_computer: Deployment | None = None
    step: str = COMPILED_STEP

    def __post_init__(self) -> None:
        if (self.listen is None) == (self.connect is None):
            raise InputError(
                "the controller needs exactly one of listen=HOST:PORT or "
                f"connect=HOST:PORT, got listen={self.listen} connect={self.connect}"
            )
        if self.step not in STEP_IMPLEMENTATIONS:
            raise InputError(
                f"step must be one of {', '.join(STEP_IMPLEMENTATIONS)}, got {self.step!r}"
            )
        if not self.spin_s >= 0.0:
            raise InputError(f"spin_s must be >= 0, got {self.spin_s!r}")


class SideTask(Protocol):
    """What the controller loop serves besides the flight (e.g. --gcs-listen's socket):
    opened with the process, polled once per pass of the loop (at least every 50 ms), closed."""

    def open(self) -> None: ...
    def poll(self) -> None: ...
    def close(self) -> None: ...


def idle_before_spin_s(now_ns: int, next_state_ns: int | None, held_due_ns: int | None) -> float:
    """How long the controller's next wait blocks before it busy-polls [s]: in a real-time
    flight (next_state_ns, monotonic, known) until SPIN_LEAD_S before the next state or the
    earliest held answer (held_due_ns, None: none) is due; otherwise 0 (the next state may come
    at once)."""
    if next_state_ns is None:
        return 0.0
    wake_ns = next_state_ns if held_due_ns is None else min(next_state_ns, held_due_ns)
    return max((wake_ns - now_ns) / NS_PER_S - SPIN_LEAD_S, 0.0)
