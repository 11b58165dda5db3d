"""Real-time flights over real UDP with a real controller process: report, loss, failsafe."""

import dataclasses
import json
import logging

import numpy as np
import pytest

from quadcosim.link.relay.impairment import Impairment
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.scenarios.experiments.latency import (
    HISTOGRAM_FILE,
    LATENCY_FILE,
    SWEEP_FILE,
    LatencyRequest,
    run_latency,
    scenario_at_rate,
)
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.flight.simulate import FlightAborted, simulate
from quadcosim.scenarios.flight.transports import TransportOptions, make_transport
from quadcosim.scenarios.spec.scenario import load_scenario

CONTROLLER = "pid"
DURATION_S = 1.0
STEP_S = 0.01


@pytest.mark.realtime
def test_realtime_100_hz_completes_with_its_latency_report(tmp_path):
    out = tmp_path / "lat"
    document = run_latency(
        LatencyRequest("figure8", CONTROLLER, out, rate_hz=100.0, duration_s=DURATION_S)
    )
    assert document["status"] == "completed" and document["steps"] == 100
    written = json.loads((out / LATENCY_FILE).read_text())
    assert (out / HISTOGRAM_FILE).stat().st_size > 0
    latency = written["state_to_actuator_latency_ms"]
    after_hold = document["steps"] - 1  # the startup hold is not a real-time sample
    # Every step after the hold is either answered (one latency sample) or counted lost; on a
    # loaded machine the controller may answer only the newest of several states it finds.
    lost = written["packets"]["lost"]
    assert latency["count"] + lost == after_hold
    assert latency["count"] >= after_hold // 2
    assert written["deadline_misses"] >= lost
    assert 0.0 < latency["p50"] <= latency["p95"] <= latency["p99"] <= latency["max"]
    assert written["timesync_rtt_ms"]["count"] > 0
    assert written["tick_jitter_ms"]["count"] == after_hold  # one tick per step, not timed
    assert written["packets"]["sent"] > 2 * after_hold
    assert np.isfinite(written["metrics"]["rmse_m"])


@pytest.mark.realtime
def test_five_percent_loss_completes_and_counts_misses(tmp_path):
    out = tmp_path / "lossy"
    document = run_latency(
        LatencyRequest(
            "figure8",
            CONTROLLER,
            out,
            duration_s=DURATION_S,
            impairment=Impairment(loss=0.05),
            seed=3,
        )
    )
    assert document["status"] == "completed"
    relay = document["relay"]
    dropped = relay["upstream"]["dropped"] + relay["downstream"]["dropped"]
    assert dropped > 0
    assert document["deadline_misses"] > 0 and document["packets"]["lost"] > 0
    assert document["deadline_misses"] >= document["packets"]["lost"] - 1
    assert document["failsafe_steps"] == 0


@pytest.mark.realtime
def test_delay_sweep_writes_the_rmse_plot(tmp_path):
    out = tmp_path / "sweep"
    document = run_latency(
        LatencyRequest("figure8", CONTROLLER, out, duration_s=0.5, sweep_delay_ms=(0.0, 20.0))
    )
    rows = document["sweep"]
    assert [row["delay_ms"] for row in rows] == [0.0, 20.0]
    assert rows[1]["latency_p50_ms"] > 40.0 > rows[0]["latency_p50_ms"]  # two 20 ms legs
    assert rows[1]["deadline_misses"] > rows[0]["deadline_misses"]
    assert (out / SWEEP_FILE).stat().st_size > 0


def test_rate_must_give_whole_milliseconds():
    scenario = load_scenario("figure8")
    assert scenario_at_rate(scenario, 250.0).control_period_s == 0.004
    with pytest.raises(ValueError, match="whole number of milliseconds"):
        scenario_at_rate(scenario, 300.0)


@pytest.mark.realtime
def test_killed_controller_engages_the_failsafe_and_ends_clearly(caplog):
    scenario = load_scenario("figure8").with_duration(3.0)
    timing = LinkTiming(link_timeout_s=0.2, failsafe_abort_s=0.3)
    transport = make_transport(
        "realtime", CONTROLLER, controller_config(scenario), TransportOptions(timing=timing)
    )
    kill_step = 50

    def kill(step, steps):
        if step == kill_step:
            transport.child.process.kill()

    with caplog.at_level(logging.WARNING, logger="quadcosim.link"):
        with pytest.raises(FlightAborted, match="controller link lost") as aborted:
            simulate(scenario, transport, progress=kill)
    # a loaded machine may stall the controller long enough for an earlier, passing failsafe
    failsafe = [e for e in transport.stats.events if e.kind == "failsafe" and e.step >= kill_step]
    assert len(failsafe) == 1
    noticed_s = (failsafe[0].step - kill_step) * STEP_S
    assert 0.0 < noticed_s <= 0.5  # real time: simulation time is wall time
    assert any("failsafe" in r.getMessage() for r in caplog.records)
    record = aborted.value.record
    assert kill_step < record.completed_steps < scenario.steps
    hover = scenario.nominal_params().hover_thrust_n / 4.0
    held = record.rotor_thrusts_n[failsafe[0].step : record.completed_steps]
    np.testing.assert_allclose(held, hover)
    assert record.status == "aborted" and "exited with code" in record.message


@pytest.mark.realtime
def test_realtime_resumes_when_the_controller_is_restarted(restart_controller):
    # On a loaded machine the new process may take seconds to start, all held in the failsafe's
    # open-loop hover, which keeps the attitude but not the position: this test is about the
    # link coming back, so the divergence bound is out of its way.
    # The restart below waits for the new process, up to ~3 s on a loaded machine, while the
    # real-time schedule runs on: 6 s of flight leave it time to fly the rest.
    scenario = dataclasses.replace(
        load_scenario("figure8").with_duration(6.0), divergence_error_m=1e3
    )
    timing = LinkTiming(failsafe_abort_s=10.0)
    transport = make_transport(
        "realtime", CONTROLLER, controller_config(scenario), TransportOptions(timing=timing)
    )

    def restart(step, steps):
        if step == 30:
            restart_controller(transport, wait=True)

    record = simulate(scenario, transport, progress=restart)
    assert record.status == "completed"
    # the restart waits (in the step callback) until the new controller is up, however long a
    # loaded machine takes; the flight then finds no fresh answer and fails safe, until the new
    # controller answers
    after = [e for e in transport.stats.events if e.step >= 30]
    failsafe = next(e for e in after if e.kind == "failsafe")
    restored = next(e for e in after if e.kind == "link-restored")
    assert failsafe.step < restored.step < scenario.steps  # the new controller flew the rest
    assert transport.stats.failsafe_steps >= restored.step - failsafe.step  # hover held between
    held = record.rotor_thrusts_n[failsafe.step : restored.step]
    np.testing.assert_allclose(held, scenario.nominal_params().hover_thrust_n / 4.0)
