"""A junk flood from another address at a listening controller, during a lockstep flight: the
controller screens before it decodes (docs/mavlink.md §2), so the flight is bit-identical to one
without. Before the screen a flood of ~13k datagrams/s aborted the flight: the controller
decoded every datagram before it looked at who sent it."""

import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.flight.simulate import simulate
from quadcosim.scenarios.flight.transports import TransportOptions, make_transport
from quadcosim.scenarios.spec.scenario import load_scenario

INTRUDER = Path(__file__).with_name("intruder.py")
FLOOD_RATE_PER_S = 15_000
"""What the flooding process aims at; the issue's goal is >= 10k datagrams/s."""
GOAL_RATE_PER_S = 10_000
FLIGHT_S = 3.0


def _fly(endpoint):
    scenario = load_scenario("figure8").with_duration(FLIGHT_S)
    transport = make_transport(
        "lockstep",
        "pid",
        controller_config(scenario),
        TransportOptions(controller_endpoint=endpoint),
    )
    return simulate(scenario, transport), transport


def _flood(endpoint):
    return subprocess.Popen(
        [sys.executable, str(INTRUDER), "random", "--rate", str(FLOOD_RATE_PER_S), endpoint],
        stdout=subprocess.PIPE,
        text=True,
    )


@pytest.mark.realtime  # the flood is paced by the wall clock; its rates are reported, not asserted
def test_a_junk_flood_from_another_address_leaves_a_lockstep_flight_bit_identical(
    listen_controller, stop_controller, record_property
):
    process, endpoint = listen_controller()
    reference, _ = _fly(endpoint)
    flood = _flood(endpoint)
    try:
        assert flood.stdout.readline().strip() == "intruding"
        flight_started = time.monotonic()
        record, transport = _fly(endpoint)
        flight_s = time.monotonic() - flight_started
    finally:
        flood.terminate()
        said, _ = flood.communicate(timeout=20)
    sent, flood_s = re.search(r"sent (\d+) in ([\d.]+) s", said).groups()
    sent_rate_per_s = int(sent) / float(flood_s)
    _, summary = stop_controller(process)

    assert record.status == "completed", record.message
    np.testing.assert_array_equal(record.position_m, reference.position_m)
    np.testing.assert_array_equal(record.rotor_thrusts_n, reference.rotor_thrusts_n)
    report = transport.report()
    assert report["packets"]["lost"] == 0  # (a busy machine may add resends: late, not lost)
    screen, udp = summary["screen"], summary["udp"]
    # every datagram from another address was screened: dropped unparsed, or decoded within
    # the budget and then judged (the flood's bit-flipped packets fail their CRC)
    assert screen["strangers"] == screen["bad_header"] + screen["over_budget"] + screen["admitted"]
    assert summary["gate"]["peer_changes"] == 1 and summary["handler_errors"] == 0
    assert summary["session"]["flights"] == 2
    # the flood reached the controller all through the flight: at least one of its datagrams
    # per step (it aims at 15,000 a second, tens a step; an absolute rate would fail a busy
    # machine, so the rates reached are reported, not asserted)
    assert screen["strangers"] >= record.completed_steps, (screen, udp)
    received_rate_per_s = screen["strangers"] / float(flood_s)
    record_property("flood_sent_per_s", round(sent_rate_per_s))
    record_property("flood_received_per_s", round(received_rate_per_s))
    record_property("flight_wall_s", round(flight_s, 3))
    print(
        f"flood: {sent_rate_per_s:.0f} datagrams/s sent, {received_rate_per_s:.0f}/s received "
        f"by the controller (goal >= {GOAL_RATE_PER_S}/s"
        + ("" if sent_rate_per_s >= GOAL_RATE_PER_S else "; not reached: a busy machine")
        + f"), over a {flight_s:.2f} s lockstep flight"
    )
