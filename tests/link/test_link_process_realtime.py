"""Real-time flights over real UDP with a real controller process: report, loss, failsafe."""

import json
import logging

import numpy as np
import pytest

from quadcosim.link.relay import Impairment
from quadcosim.link.timing import LinkTiming
from quadcosim.scenarios.config import load_scenario
from quadcosim.scenarios.latency import (
    HISTOGRAM_FILE,
    LATENCY_FILE,
    SWEEP_FILE,
    LatencyRequest,
    run_latency,
    scenario_at_rate,
)
from quadcosim.scenarios.run import controller_config
from quadcosim.scenarios.simulate import FlightAborted, simulate
from quadcosim.scenarios.transports import TransportOptions, make_transport

CONTROLLER = "pid"
DURATION_S = 1.0
STEP_S = 0.01


def test_realtime_100_hz_completes_with_its_latency_report(tmp_path):
    out = tmp_path / "lat"
    document = run_latency(
        LatencyRequest("figure8", CONTROLLER, out, rate_hz=100.0, duration_s=DURATION_S)
    )
    assert document["status"] == "completed" and document["steps"] == 100
    written = json.loads((out / LATENCY_FILE).read_text())
    assert (out / HISTOGRAM_FILE).stat().st_size > 0
    latency = written["state_to_actuator_latency_ms"]
    assert latency["count"] == 99  # every step after the startup hold
    assert 0.0 < latency["p50"] <= latency["p95"] <= latency["p99"] <= latency["max"]
    assert written["timesync_rtt_ms"]["count"] > 0 and written["tick_jitter_ms"]["count"] == 99
    assert written["packets"]["lost"] == 0 and written["packets"]["sent"] > 200
    assert np.isfinite(written["metrics"]["rmse_m"])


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
    failsafe = [e for e in transport.stats.events if e.kind == "failsafe"]
    assert len(failsafe) == 1
    noticed_s = (failsafe[0].step - kill_step) * STEP_S
    assert 0.0 < noticed_s <= 0.5  # real time: simulation time is wall time
    assert any("failsafe" in r.getMessage() for r in caplog.records)
    record = aborted.value.record
    assert kill_step < record.completed_steps < scenario.steps
    hover = scenario.nominal_params().hover_thrust_n / 4.0
    held = record.rotor_thrusts_n[failsafe[0].step : record.completed_steps]
    np.testing.assert_allclose(held, hover)
    assert "exited with code" in record.status


def test_realtime_resumes_when_the_controller_is_restarted():
    import subprocess

    from quadcosim.link.spawn import controller_command
    from quadcosim.link.udp import format_address

    scenario = load_scenario("figure8").with_duration(3.0)
    timing = LinkTiming(failsafe_abort_s=10.0)
    transport = make_transport(
        "realtime", CONTROLLER, controller_config(scenario), TransportOptions(timing=timing)
    )
    replacement = []

    def restart(step, steps):
        if step == 30:
            transport.child.process.kill()
            transport.child.process.wait()
            replacement.append(
                subprocess.Popen(
                    controller_command(
                        [
                            "--controller",
                            CONTROLLER,
                            "--connect",
                            format_address(transport.link.address),
                            "--exit-with-parent",
                        ]
                    ),
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )

    try:
        record = simulate(scenario, transport, progress=restart)
    finally:
        for process in replacement:
            process.kill()
            process.wait()
    assert record.status == "completed"
    kinds = [e.kind for e in transport.stats.events]
    assert kinds.index("failsafe") < kinds.index("link-restored")
    failsafe = next(e for e in transport.stats.events if e.kind == "failsafe")
    restored = next(e for e in transport.stats.events if e.kind == "link-restored")
    assert transport.stats.failsafe_steps == restored.step - failsafe.step  # hover held between
    assert restored.step < scenario.steps  # the new controller flew the rest
