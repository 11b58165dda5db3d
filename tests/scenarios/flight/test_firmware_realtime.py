"""Real time against a real free-running SITL (scenarios/flight/firmware_realtime.py): what the
pacing counts adds up, whatever the machine's load, and the firmware runs with the timer slack
the bench gives it.

No bound here depends on timing: on a busy machine more ticks are late and more are misses,
but every tick is a miss or has the latency of the motor packet that answered it, each latency
lies within the wait it was timed in, and the jitter is never negative. The SITL is the lockstep
build run without the lockstep clock (CI builds that one): on the wall clock it free-runs, its
PID loop gated on each state packet, and answers each with one motor packet (disarmed: zeros).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from quadcosim.contract import VehicleState
from quadcosim.link.firmware.imu import Imu
from quadcosim.link.firmware.sitl_config import FIRMWARE_PERIOD_S
from quadcosim.link.firmware.sitl_process import TIMER_SLACK_NS, SitlProcess
from quadcosim.scenarios.flight.firmware_realtime import RealtimePace
from quadcosim.vehicle import VehicleParams

ANSWERS = 50
"""Motor packets to time before the counts are checked."""
MAX_TICKS = 20_000
"""A bound on the loop (20 s of ticks), never reached unless the firmware stops answering."""
NO_FAILSAFE_S = 3600.0
"""A starved firmware is a miss here, not the flight's end: this test checks the counts."""
CHANNELS = (1500, 1500, 1000, 1500, 1000)


def _slack_ns(pid: int | str) -> int:
    return int(Path(f"/proc/{pid}/timerslack_ns").read_text())


def test_the_paced_counts_add_up_on_a_free_running_firmware(firmware, tmp_path) -> None:
    vehicle = VehicleParams()
    imu = Imu(vehicle.gravity_m_s2, FIRMWARE_PERIOD_S)
    rest = VehicleState.hover_at(np.zeros(3))
    pace = RealtimePace(FIRMWARE_PERIOD_S, failsafe_s=NO_FAILSAFE_S)
    sitl = SitlProcess(firmware, tmp_path)
    sitl.start()
    try:
        slack_ns = _slack_ns(sitl._process.pid)
        pace.exchange(sitl, imu.packet, rest, CHANNELS, flying=False)  # the tick before
        while len(pace.latency_ns) < ANSWERS and pace.ticks < MAX_TICKS:
            pace.exchange(sitl, imu.packet, rest, CHANNELS, flying=True)
    finally:
        sitl.close()
    report = pace.report()
    assert slack_ns == TIMER_SLACK_NS
    assert _slack_ns("self") != TIMER_SLACK_NS  # the control: the bench's own is not changed
    assert report["state_to_motor_latency_ms"]["count"] >= ANSWERS
    assert report["packets"] == report["flight_ticks"] + 1
    assert report["state_to_motor_latency_ms"]["count"] == (
        report["flight_ticks"] - report["motor_misses"]
    )
    assert 0 <= report["late_packets"] <= report["flight_ticks"]
    assert min(pace.latency_ns) > 0.0
    # timed in the wait from its state packet (sent after tick k) to tick k+1 and that tick's
    # lateness: at most a period plus the largest lateness
    assert max(pace.latency_ns) <= FIRMWARE_PERIOD_S * 1e9 + max(pace.tick_jitter_ns)
    assert min(pace.tick_jitter_ns) >= 0.0
    assert len(pace.tick_jitter_ns) == report["flight_ticks"]
