"""Lockstep flights whose controller process flies the compiled controllers (--step compiled,
controller/compiled_stepper.py) against the same flights with its Python controllers."""

import math
from dataclasses import replace

import numpy as np
import pytest
from pymavlink import mavutil

from quadcosim.controller.controller_library import load_library
from quadcosim.link.wire import codec
from quadcosim.registry import COMPILED_STEP, PYTHON_STEP
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.flight.simulate import simulate
from quadcosim.scenarios.flight.transports import TransportOptions, make_transport
from quadcosim.scenarios.spec.scenario import load_scenario

DURATION_S = 2.0
POSITION_TOLERANCE_M = 1e-9
"""As tests/scenarios/flight/test_compiled_step.py's for the in-process compiled step: far above
the rounding of a few hundred steps (~1e-13 m), far below what a 1 % gain moves (~1e-4 m)."""
CHANGE = 1.01
SAME_FIELDS = ("position_m", "rotor_thrusts_n", "thrust_torque", "alpha", "mpc_triggered", "gains")
"""What the flights must agree on (controller_ms is each one's own time)."""


def _fly(controller: str, step: str, tlog=None, config=None):
    scenario = load_scenario("figure8").with_duration(DURATION_S)
    config = config or controller_config(scenario)
    options = TransportOptions(controller_step=step, tlog_path=tlog)
    transport = make_transport("lockstep", controller, config, options)
    record = simulate(scenario, transport)
    return record, transport.report()


STEP_MESSAGES = (
    "ODOMETRY",
    "SET_POSITION_TARGET_LOCAL_NED",
    "HIL_ACTUATOR_CONTROLS",
    "DEBUG_FLOAT_ARRAY",
)
"""The step's messages in the tlog (the session's carry a random id and wall-clock stamps)."""
WALL_CLOCK = {codec.INTERNALS_LAYOUT.index(name) for name in ("mpc_solve_ms", "controller_ms")}
"""DEBUG_FLOAT_ARRAY's values that are measured times."""


def _tlog_messages(path) -> list[tuple]:
    """The step messages the simulator side recorded, in order, but DEBUG_FLOAT_ARRAY's times
    (WALL_CLOCK_VALUES: each flight's own)."""
    log = mavutil.mavlink_connection(str(path))
    out = []
    while (msg := log.recv_match(type=list(STEP_MESSAGES))) is not None:
        fields = msg.to_dict()
        if msg.get_type() == "DEBUG_FLOAT_ARRAY":
            fields["data"] = [v for i, v in enumerate(fields["data"]) if i not in WALL_CLOCK]
        out.append(repr(fields))
    log.close()
    return out


CLOCK_DRIVEN = {
    "session": ("timesync_answered",),
    "link": ("packets_sent", "packets_accepted"),
}
SIMULATOR_CLOCK_DRIVEN = ("sent", "accepted")
"""The simulator side's packet counts that TIMESYNC and HEARTBEAT are among."""
"""Counters of what the wall clock drives (TIMESYNC every second or so, HEARTBEAT at 1 Hz),
which two flights of different wall time need not share; the step's packets are the tlogs'."""


def _summary(report: dict) -> dict:
    """The controller process's counters but how many steps the C flew, its socket's datagram
    counts and CLOCK_DRIVEN."""
    summary = dict(report["controller_process"]["summary"])
    summary.pop("compiled_steps")
    summary.pop("udp")
    for layer, names in CLOCK_DRIVEN.items():
        summary[layer] = {k: v for k, v in summary[layer].items() if k not in names}
    return summary


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    assert load_library() is not None, "the compiled controllers did not build here"
    folder = tmp_path_factory.mktemp("compiled-controllers")
    return {
        (controller, step): _fly(controller, step, folder / f"{controller}-{step}.tlog")
        + (folder / f"{controller}-{step}.tlog",)
        for controller in ("pid", "parallel")
        for step in (COMPILED_STEP, PYTHON_STEP)
    }


@pytest.mark.parametrize("controller", ["pid", "parallel"])
def test_the_compiled_controllers_fly_the_python_controllers_flight(flights, controller):
    compiled, compiled_report, _ = flights[controller, COMPILED_STEP]
    python, python_report, _ = flights[controller, PYTHON_STEP]
    assert compiled.status == python.status == "completed"
    assert compiled.completed_steps == python.completed_steps
    n = compiled.completed_steps
    np.testing.assert_allclose(
        compiled.position_m[:n], python.position_m[:n], rtol=0, atol=POSITION_TOLERANCE_M
    )
    np.testing.assert_array_equal(compiled.mpc_triggered[:n], python.mpc_triggered[:n])
    flown_c = compiled_report["controller_process"]["summary"]["compiled_steps"]
    assert python_report["controller_process"]["summary"]["compiled_steps"] is None
    solves = int(np.sum(compiled.mpc_triggered[:n]))
    assert flown_c == n - solves  # every step but the solves (Python's) was the C's
    if controller == "parallel":
        assert 0 < solves < n


@pytest.mark.parametrize("controller", ["pid", "parallel"])
def test_counters_stats_and_tlogs_are_the_python_paths(flights, controller):
    (_, compiled, compiled_tlog), (_, python, python_tlog) = (
        flights[controller, COMPILED_STEP],
        flights[controller, PYTHON_STEP],
    )
    assert _summary(compiled) == _summary(python)
    for key in ("answered_steps", "internals_missing", "deadline_misses"):
        assert compiled[key] == python[key], key
    packets = [{k: v for k, v in r["packets"].items() if k not in SIMULATOR_CLOCK_DRIVEN}
               for r in (compiled, python)]  # fmt: skip
    assert packets[0] == packets[1]
    assert _tlog_messages(compiled_tlog) == _tlog_messages(python_tlog)


def test_a_one_percent_gain_change_fails_the_flights_tolerance(flights):
    """The negative control: the same comparison catches a 1 % kp change."""
    python = flights["pid", PYTHON_STEP][0]
    config = controller_config(load_scenario("figure8"))
    gains = config.position_pid
    changed = replace(config, position_pid=replace(gains, kp_1_s2=CHANGE * gains.kp_1_s2))
    record, _ = _fly("pid", COMPILED_STEP, config=changed)
    difference_m = np.max(np.abs(record.position_m - python.position_m))
    assert difference_m > POSITION_TOLERANCE_M and math.isfinite(difference_m)
