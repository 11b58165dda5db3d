"""A PID flight in this process loads no MPC: `quadcosim run --controller pid`, a campaign's or a
compare's PID flights and their pool workers start without OSQP, scipy and jinja2 (about 0.2 s
of CPU at each process start here); an MPC flight, the control, loads them."""

import json
import subprocess
import sys

MPC_STACK = ("jinja2", "osqp", "scipy")

FLY = """
import json, sys
from quadcosim.scenarios.experiments.run import run_and_write
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.flight.simulate import simulate
from quadcosim.scenarios.flight.transports import TransportOptions, make_transport
from quadcosim.scenarios.spec.scenario import load_scenario

scenario = load_scenario("hover").with_duration(0.1)
config = controller_config(scenario)
transport = make_transport("inproc", {controller!r}, config, TransportOptions())
record = simulate(scenario, transport)
assert record.completed_steps == scenario.steps
print(json.dumps(sorted(m for m in {stack!r} if m in sys.modules)))
"""


def _loaded_by_a_flight_of(controller: str) -> list[str]:
    done = subprocess.run(
        [sys.executable, "-c", FLY.format(controller=controller, stack=MPC_STACK)],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    return json.loads(done.stdout.splitlines()[-1])


def test_a_pid_flight_loads_no_mpc():
    assert _loaded_by_a_flight_of("pid") == []


def test_an_mpc_flight_loads_it_the_control():
    assert _loaded_by_a_flight_of("mpc") == list(MPC_STACK)
