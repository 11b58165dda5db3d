"""link/ as installed: every subpackage listed, its __init__ empty, the light modules light."""

import json
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LINK = ROOT / "link"
LIGHT_MODULES = (
    "quadcosim.link.simulator.timing",
    "quadcosim.link.simulator.transport_options",
    "quadcosim.link.flight_controller.process_options",
    "quadcosim.link.relay.impairment",
    "quadcosim.link.wire.udp",
)
"""What `quadcosim --help` imports while it builds its parser."""


def _subpackages():
    return sorted(p.parent for p in LINK.rglob("__init__.py") if p.parent != LINK)


def test_every_subpackage_is_in_the_packages_list():
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    names = {"quadcosim.link." + ".".join(p.relative_to(LINK).parts) for p in _subpackages()}
    assert names and names <= set(setuptools["packages"])


def test_subpackage_inits_are_empty():
    assert all(not (p / "__init__.py").read_text().strip() for p in _subpackages())


def test_the_modules_the_command_line_needs_load_neither_numpy_nor_pymavlink():
    code = (
        "import json, sys\n"
        + "".join(f"import {name}\n" for name in LIGHT_MODULES)
        + "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules} & "
        + "{'numpy', 'pymavlink'})))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert json.loads(done.stdout) == []


def test_a_pid_controller_process_loads_neither_osqp_nor_scipy():
    """Every controller process start paid ~0.1 s for OSQP and scipy; a PID flies without."""
    code = (
        "import json, sys\n"
        "from quadcosim.link.flight_controller.controller_command import run_controller_process\n"
        "from quadcosim.controller.config import ControllerConfig\n"
        "from quadcosim.controller.factory import make_controller\n"
        "config = ControllerConfig()\n"  # as the process builds it: not through scenarios/
        "def heavy():\n"
        "    return sorted({m.split('.')[0] for m in sys.modules} & {'osqp', 'scipy'})\n"
        "make_controller('pid', config)\n"
        "pid = heavy()\n"
        "make_controller('mpc', config)\n"
        "print(json.dumps([pid, heavy()]))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    pid, mpc = json.loads(done.stdout.splitlines()[-1])
    assert pid == [] and mpc == ["osqp", "scipy"]  # an MPC needs both: the control
