"""A controller as it runs on a modelled flight computer: its task program on the executive.

One construction for every transport: the in-process one (scenarios/flight/timed_inproc.py)
and the controller process (link/flight_controller/timed_answers.py) fly the same tasks, priced
by the same cost model, so their modelled times agree (docs/scheduling.md).
"""

from __future__ import annotations

from quadcosim.contract import Controller
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.task_programs import task_program
from quadcosim.timing.activation_cost import activation_cost
from quadcosim.timing.deployment import Deployment
from quadcosim.timing.executive import Executive, hover_output
from quadcosim.vehicle import VehicleParams


def deployed_executive(
    controller: Controller,
    mixer: Mixer,
    computer: Deployment,
    control_period_s: float,
    vehicle: VehicleParams,
) -> Executive:
    """The executive running `controller`'s tasks on `computer` every control_period_s [s],
    the motors at the hover thrust of `vehicle` (the controller's nominal model) before the
    first command."""
    fast = computer.attitude_period_s is not None
    fast = fast and computer.attitude_period_s < control_period_s
    program = task_program(
        controller, mixer, computer.mpc, computer.mpc_period_steps(control_period_s), fast
    )
    return Executive(
        program,
        activation_cost(computer.target),
        computer,
        control_period_s,
        hover_output(vehicle.hover_thrust_n),
    )
