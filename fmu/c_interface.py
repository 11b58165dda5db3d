"""An open Plant's step as compiled code calls it: the FMU's own step functions (from the
library fmpy loaded), its instance, the value references and buffers the Plant steps with
(CStepInterface, from Plant.c_interface). The compiled loop of scenarios/flight/ steps the plant
through these, then tells the Plant how far it got."""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from quadcosim.fmu.fmi3_adapter import TERMINATE_MESSAGE
from quadcosim.fmu.plant_errors import FMI_ERROR, PlantError

FAILED_SET, FAILED_DO_STEP, FAILED_GET, TERMINATED = 1, 2, 3, 4
"""What a compiled step reports when it stops at the plant: which of the three step functions
refused (their order in STEP_FUNCTIONS, from 1), or the FMI 3.0 FMU asked to terminate."""


@dataclass(frozen=True)
class CStepInterface:
    """What compiled code needs to step an open Plant exactly as Plant.step_outputs does.

    Addresses are ints (0 for none). The functions are the version's own (fmi2SetReal,
    fmi2DoStep, fmi2GetReal or fmi3SetFloat64, fmi3DoStep, fmi3GetFloat64, `fmi3` says which),
    called with the Plant's instance, input and output value references and buffers (inputs
    f1..f4, Fx, Fy, Fz; outputs in Plant.output_names order). `state_index`: the output index of
    x, vx, phi, p. `record_steps(n)` tells the Plant n communication steps were taken;
    `raise_for(failed, status)` raises the PlantError the Plant would have raised.
    """

    component: int
    set_real: int
    do_step: int
    get_real: int
    fmi3: bool
    input_refs: ctypes.Array[Any]
    output_refs: ctypes.Array[Any]
    inputs: ctypes.Array[Any]
    outputs: ctypes.Array[Any]
    state_index: tuple[int, ...]
    start_time_s: float
    step_s: float
    steps_taken: Callable[[], int]
    """The communication steps the Plant has taken (now)."""
    record_steps: Callable[[int], None]
    check: Callable[[str, int], None]
    function_names: tuple[str, str, str]
    time_s: Callable[[], float]
    log: Callable[[], list[str]]
    is_open: Callable[[], bool]
    """Whether the instance is still the Plant's (False once closed: its address is freed)."""
    held_steps: bool = False
    """Whether the FMU takes n communication steps in one doStep of n step_s, bit for bit as n
    calls (ours: Plant.step_outputs' steps > 1); else compiled code steps them one by one."""

    def require_open(self) -> None:
        """Raise what a step of a closed Plant raises, before compiled code would step the
        freed instance."""
        if not self.is_open():
            self.check(self.function_names[0], FMI_ERROR)

    def raise_for(self, failed: int, status: int) -> None:
        """Raise what Plant.step_outputs raises when step function `failed` (FAILED_*) returns
        `status`, or when the FMU asked to terminate (TERMINATED)."""
        if failed == TERMINATED:
            raise PlantError("fmi3DoStep", status, self.time_s(), [*self.log(), TERMINATE_MESSAGE])
        self.check(self.function_names[failed - 1], status)
        raise PlantError(self.function_names[failed - 1], status, self.time_s(), self.log())


def function_address(library: ctypes.CDLL, name: str) -> int:
    """The address of a library's function, as an int."""
    return ctypes.cast(getattr(library, name), ctypes.c_void_p).value or 0
