"""How to run the controller process: ControllerProcessOptions (standard library only, so the
command line can show its defaults without loading the link)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from quadcosim.controller.config import ControllerConfig
from quadcosim.errors import InputError
from quadcosim.link.udp import Address

DEFAULT_STATE_TIMEOUT_S = 0.5
DEFAULT_SPIN_S = 0.002


@dataclass(frozen=True)
class ControllerProcessOptions:
    """How to run the controller process.

    controller: pid | mpc | cascade | parallel; listen / connect: where to wait for the
    simulator, or where to reach it (exactly one; link/controller_process.py); signing_key:
    32-byte key file or None; lockstep: set the LOCKSTEP flag in HIL_ACTUATOR_CONTROLS;
    state_timeout_s: failsafe after this long without ODOMETRY [s]; spin_s: busy-poll this
    long before blocking [s]; exit_with_parent: stop when the parent process goes away (for a
    spawned controller).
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

    def __post_init__(self) -> None:
        if (self.listen is None) == (self.connect is None):
            raise InputError(
                "the controller needs exactly one of listen=HOST:PORT or "
                f"connect=HOST:PORT, got listen={self.listen} connect={self.connect}"
            )
        if not self.spin_s >= 0.0:
            raise InputError(f"spin_s must be >= 0, got {self.spin_s!r}")
