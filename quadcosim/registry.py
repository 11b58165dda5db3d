"""The names users type, and nothing else: importing this costs nothing, so the command line can
offer them as choices before any heavy module loads. Each part builds from these names
(controller/factory.py, scenarios/flight/transports.py); tests/quadcosim/test_registry.py
checks that every name builds."""

from __future__ import annotations

CONTROLLER_NAMES = ("pid", "mpc", "cascade", "parallel")
"""The paper's controllers A-D (controller/factory.py builds them)."""
OFFSET_FREE_SUFFIX = "-of"
OFFSET_FREE_CONTROLLER_NAMES = ("mpc-of", "cascade-of", "parallel-of")
"""B, C and D with the offset-free MPC (docs/controllers.md, "Offset-free MPC"): each is its
paper controller's name with OFFSET_FREE_SUFFIX."""
ALL_CONTROLLER_NAMES = CONTROLLER_NAMES + OFFSET_FREE_CONTROLLER_NAMES
"""Every controller controller/factory.py builds."""
FIRMWARE_NAMES = ("betaflight",)
"""Flight-controller firmware the bench builds and flies in the loop (docs/firmware.md)."""
FIRMWARE_CONTROLLER_NAMES = ("betaflight-pid", "betaflight-mpc")
"""Betaflight SITL as the inner loop under our outer position loop (the paper's PID position
loop, or controller C's outer MPC) as a companion computer sending it RC commands
(docs/firmware.md). Opt-in: not among ALL_CONTROLLER_NAMES, the default set."""
INPROC, LOCKSTEP, REALTIME = "inproc", "lockstep", "realtime"
TRANSPORT_NAMES = (INPROC, LOCKSTEP, REALTIME)
"""How the simulation loop reaches the controller (scenarios/flight/transports.py builds them)."""
UDP_TRANSPORT_NAMES = (LOCKSTEP, REALTIME)
COMPILED_STEP, PYTHON_STEP = "compiled", "python"
STEP_IMPLEMENTATIONS = (COMPILED_STEP, PYTHON_STEP)
"""How an in-process flight's steps run (`--step`, a scenario's `step`; docs/experiments.md,
"The compiled step"): compiled C (scenarios/flight/c/compiled_step.c, the default where it
applies) or the Python reference, which computes the same numbers."""
IDEAL_FLIGHT_COMPUTER = "ideal"
FLIGHT_COMPUTER_NAMES = (IDEAL_FLIGHT_COMPUTER, "stm32f405", "stm32h743", "paper")
"""The shipped flight computers (`--flight-computer`, a scenario's [flight_computer] target):
ideal, zero compute time (the default: every command acts at the instant its state was
sampled); Cortex-M4F 168 MHz; Cortex-M7 480 MHz (Pixhawk 6 class); the paper's MPC timing
(docs/scheduling.md); timing/activation_cost.py prices their work."""
CATEGORICAL_FACTORS = {"flight_computer": FLIGHT_COMPUTER_NAMES}
"""A campaign's categorical factor keys -> their levels' names; the flights table stores a
level as its index in the names (scenarios/campaign/factors.py)."""
MPC_TASK_MODES = ("inline", "async")
"""Where the MPC of parallel and cascade runs on a flight computer: inside the control task,
or as a task of its own at a lower priority (docs/scheduling.md)."""
PAPER_SCENARIOS = ("figure8", "pulse-wind", "continuous-wind", "mismatch")
"""The shipped scenarios of the paper's experiments, in its order."""
CAMPAIGN_MAX_SAMPLES = 1000
"""The sample cap of `campaign run --until-ci` unless --max-samples says otherwise."""
