"""Real time against a real free-running SITL (scenarios/flight/firmware_realtime.py): what the
pacing counts adds up, whatever the machine's load, and the firmware runs with the timer slack
the bench gives it.

No bound here depends on timing: on a busy machine more ticks are late and more are misses,
but every tick is a miss or has the latency of the motor packet that answered it, each latency
lies within the wait it was timed in, and the jitter is never negative. The SITL is the lockstep
build run without the lockstep clock (CI builds that one): on the wall clock it free-runs, its
PID loop gated on each state packet, and answers each with one motor packet (disarmed: zeros).
Its scheduler must run first: RealtimePace.until_live paces held packets until its PID loop
answers, and starts again a firmware whose scheduler stalled at start (about one start in four
at load 4.2-9.4 here, link/firmware/sitl_stall.py); that is the precondition of the counts.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import pytest

from quadcosim.contract import VehicleState
from quadcosim.link.firmware.imu import Imu
from quadcosim.link.firmware.sitl_config import FIRMWARE_PERIOD_S
from quadcosim.link.firmware.sitl_launch import TIMER_SLACK_NS
from quadcosim.link.firmware.sitl_process import FirmwareError, SitlProcess
from quadcosim.link.firmware.sitl_stall import main_thread_cpu_s
from quadcosim.scenarios.flight.firmware_realtime import RealtimePace
from quadcosim.vehicle import VehicleParams

ANSWERS = 50
"""Motor packets to time before the counts are checked."""
MAX_TICKS = 20_000
"""A bound on the loop (20 s of ticks), never reached unless the firmware stops answering."""
LIVE_TIMEOUT_S = 20.0
"""A bound on until_live, reached only if the firmware's main thread gets no 50 ms of CPU."""
STOPPED_TIMEOUT_S = 0.3
"""How long a stopped firmware is paced: it runs no CPU however long it is."""
NO_FAILSAFE_S = 3600.0
"""A starved firmware is a miss here, not the flight's end: this test checks the counts."""
CHANNELS = (1500, 1500, 1000, 1500, 1000)
PERIOD_S = 0.01
"""How often the control looks at the firmware's CPU time [s]."""


def _slack_ns(pid: int | str) -> int:
    return int(Path(f"/proc/{pid}/timerslack_ns").read_text())


def _held(firmware, folder: Path) -> tuple[Imu, VehicleState, RealtimePace, SitlProcess]:
    """The IMU, the held state, a pace and a started SITL in `folder`."""
    imu = Imu(VehicleParams().gravity_m_s2, FIRMWARE_PERIOD_S)
    pace = RealtimePace(FIRMWARE_PERIOD_S, failsafe_s=NO_FAILSAFE_S)
    sitl = SitlProcess(firmware, folder)
    try:
        sitl.start()
    except BaseException:
        sitl.close()  # frees the ports: a failed start must not hold them for the next test
        raise
    return imu, VehicleState.hover_at(np.zeros(3)), pace, sitl


def test_the_paced_counts_add_up_on_a_free_running_firmware(firmware, tmp_path) -> None:
    imu, rest, pace, sitl = _held(firmware, tmp_path)
    try:
        slack_ns = _slack_ns(sitl.pid)
        pace.until_live(sitl, imu.packet, rest, CHANNELS, LIVE_TIMEOUT_S)
        before = pace.ticks
        while len(pace.latency_ns) < ANSWERS and pace.ticks < MAX_TICKS:
            pace.exchange(sitl, imu.packet, rest, CHANNELS, flying=True)
    finally:
        sitl.close()
    report = pace.report()
    assert slack_ns == TIMER_SLACK_NS
    assert _slack_ns("self") != TIMER_SLACK_NS  # the control: the bench's own is not changed
    assert report["state_to_motor_latency_ms"]["count"] >= ANSWERS
    assert before >= 2  # the first packet's answer may be sitl.c's own: not proof of a PID loop
    assert report["packets"] == report["flight_ticks"] + before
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


def test_a_firmware_without_a_core_is_not_taken_for_a_stalled_one(firmware, tmp_path) -> None:
    """until_live restarts only a firmware whose main thread runs without answering. One
    stopped (SIGSTOP: no core, as a starved one) runs no CPU: it is not started again, and the
    bound's error says it answered nothing and ran 0 s. The control: the same firmware's main
    thread's CPU time grows while it runs."""
    imu, rest, pace, sitl = _held(firmware, tmp_path)
    try:
        pid = sitl.pid
        ran_s = main_thread_cpu_s(pid)
        while main_thread_cpu_s(pid) == ran_s:  # the control: it runs
            sitl.receive(PERIOD_S)
        os.kill(pid, signal.SIGSTOP)
        with pytest.raises(FirmwareError, match=r"in time \(its main thread ran 0\.000 s"):
            pace.until_live(sitl, imu.packet, rest, CHANNELS, STOPPED_TIMEOUT_S)
        assert sitl.pid == pid  # not started again
        os.kill(pid, signal.SIGCONT)
    finally:
        sitl.close()
