"""A target file like stm32f405 whose position PID costs a given number of cycles (at 168 MHz
1e6 cycles are 6 ms): fixed work whose modelled time is long, for the flight-computer tests
over UDP."""

from __future__ import annotations

import re
from pathlib import Path

from quadcosim.timing.targets import SHIPPED_FOLDER


def slow_target(folder: Path, position_pid_cycles: int) -> Path:
    """Write folder/slow.toml; its path."""
    text = (SHIPPED_FOLDER / "stm32f405.toml").read_text()
    text = re.sub(r"(?m)^position_pid = .*$", f"position_pid = {position_pid_cycles}", text)
    path = folder / "slow.toml"
    path.write_text(text)
    return path
