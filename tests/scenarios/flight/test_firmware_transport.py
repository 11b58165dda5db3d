"""The firmware's outer loops (scenarios/flight/firmware_transport.py) without a firmware: what
the companion computer asks of Betaflight.

betaflight-mpc's heading is the reference's, not the MPC's yaw input: that input drives our
yaw PD loop, which the firmware does not have (its yaw is a rate the bench's heading hold
sends), and on the figure-8 it took the throttle (docs/firmware.md, "Results").
"""

from __future__ import annotations

import numpy as np

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.mpc_controller import plan_every_step
from quadcosim.scenarios.flight.firmware_transport import MpcOuter

CONFIG = ControllerConfig()
REFERENCE_YAW_RAD, REFERENCE_YAW_RATE_RAD_S = 0.2, 0.05
YAWED_RAD = 0.5
"""The vehicle's yaw, off the reference's: the MPC answers it with a yaw input of its own."""


def _step() -> tuple[VehicleState, ReferencePreview]:
    rows = CONFIG.preview_steps
    state = VehicleState.hover_at(np.array([0.0, 0.0, 1.0]), yaw_rad=YAWED_RAD)
    zeros = np.zeros((rows, 3))
    preview = ReferencePreview(
        np.arange(rows) * CONFIG.control_period_s,
        np.tile([0.3, 0.0, 1.0], (rows, 1)),
        zeros,
        zeros,
        np.full(rows, REFERENCE_YAW_RAD),
        np.full(rows, REFERENCE_YAW_RATE_RAD_S),
    )
    return state, preview


def test_betaflight_mpc_holds_the_reference_heading_not_its_yaw_input() -> None:
    state, preview = _step()
    outer = MpcOuter(CONFIG)
    setpoint = outer.setpoint(0.0, state, preview)
    control = MpcOuter(CONFIG)  # the same MPC's own first input, for the same step
    thrust, roll, pitch, yaw_input = plan_every_step(control.channel, 0.0, state, preview).inputs[0]
    assert setpoint.angles_rad[2] == REFERENCE_YAW_RAD
    assert setpoint.yaw_rate_ff_rad_s == REFERENCE_YAW_RATE_RAD_S
    assert abs(yaw_input - REFERENCE_YAW_RAD) > 0.1  # the control: it would have differed
    assert (setpoint.thrust_n, *setpoint.angles_rad[:2]) == (thrust, roll, pitch)
