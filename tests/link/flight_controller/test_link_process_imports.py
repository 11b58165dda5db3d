"""What a controller process loads at its start: only what its controller and options use.

Each spawned controller process (one per lockstep or real-time flight) pays for every module it
imports before it answers; these tests pin what it leaves out, with a control that loads it.
"""

import json
import subprocess
import sys

HEAVY = (
    "osqp",
    "scipy",
    "jinja2",
    "matplotlib",
    "quadcosim.timing.executive",
    "quadcosim.timing.programs",
    "quadcosim.toml_schema",
)
"""The MPC's solver stack, plotting, and the flight computer's executive and tables."""


def _loaded_after(code: str) -> list[str]:
    probe = (
        "import json, sys\n"
        + code
        + f"\nprint(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120
    )
    return json.loads(done.stdout.splitlines()[-1])


START = """
from quadcosim.cli import build_parser
from quadcosim.link.flight_controller.config_json import (
    config_from_json, config_to_json, deployment_from_json)
from quadcosim.link.flight_controller.controller_process import ControllerProcess
from quadcosim.link.flight_controller.process_options import ControllerProcessOptions
from quadcosim.controller.config import ControllerConfig

build_parser()
config = config_from_json(config_to_json(ControllerConfig()))
process = ControllerProcess(ControllerProcessOptions(
    {controller!r}, connect=("127.0.0.1", 9), config=config, flight_computer={computer}))
process.close()
"""
"""What `quadcosim controller --controller C --connect ...` does before its first HEARTBEAT."""


def test_an_ideal_pid_process_loads_no_mpc_no_plots_and_no_flight_computer():
    assert _loaded_after(START.format(controller="pid", computer=None)) == []


def test_the_controls_load_what_an_mpc_and_a_flight_computer_need():
    computer = 'deployment_from_json(\'{"target": "stm32f405"}\')'
    mpc = _loaded_after(START.format(controller="mpc", computer=None))
    assert {"osqp", "scipy"} <= set(mpc) and "quadcosim.timing.executive" not in mpc
    timed = _loaded_after(START.format(controller="pid", computer=computer))
    assert {"quadcosim.timing.executive", "quadcosim.timing.programs"} <= set(timed)
    assert "osqp" not in timed
