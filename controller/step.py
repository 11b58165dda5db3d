"""One timed controller step: update, mix to rotor thrusts, and the compute time of both.

The in-process transport and the controller process both call this, so a step costs and
measures the same wherever the controller runs.
"""

from __future__ import annotations

import time

from quadcosim.contract import ActuatorOutput, Controller, ReferencePreview, VehicleState
from quadcosim.controller.mixer import Mixer
from quadcosim.units import NS_PER_MS


def timed_step(
    controller: Controller,
    mixer: Mixer,
    t_s: float,
    state: VehicleState,
    preview: ReferencePreview,
) -> ActuatorOutput:
    """The command for time t_s [s], its rotor thrusts f1..f4 [N] and the time both took [ms]."""
    start_ns = time.perf_counter_ns()
    command = controller.update(t_s, state, preview)
    rotor_thrusts_n = mixer.rotor_thrusts(command.thrust_torque)
    elapsed_ms = (time.perf_counter_ns() - start_ns) / NS_PER_MS
    return ActuatorOutput(rotor_thrusts_n, command, elapsed_ms)
