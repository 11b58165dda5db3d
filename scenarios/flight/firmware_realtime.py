"""Real time with Betaflight's SITL free-running on the wall clock (docs/firmware.md, "Real
time"): one state packet per tick of the firmware's PID period, the newest motor packet applied.

The bench sleeps to each tick on the motor socket (select, not spin: the firmware needs the
core), so a motor packet is taken in, and its arrival timed, when it comes. The servo_packet
echoes nothing, so a motor packet is attributed to the newest state packet sent before it
arrived: its latency is the time between the two (a lower bound when an answer to an older
packet arrives after a newer one went out). A tick whose previous state packet got no motor
packet is a miss and keeps the last outputs, as the UDP link's real-time failsafe holds the last
command; no motor packet for FAILSAFE_S ends the flight (FirmwareError naming the ports).

Stamps: sitl.c re-estimates its clock's rate from every two state packets whose timestamps
are less than 20 ms apart (the timestamp step over the wall time between their arrivals, one
pair, no averaging), and its micros() is the wall clock times that rate. Real time wants the
rate 1, and a pair's arrival jitter on a busy machine swings it (measured: the firmware's
uptime 9 s after 4.7 s of wall time). The bench steps the stamps by REALTIME_STAMP_STEP_S, above
that 20 ms, so sitl.c keeps its initial rate of exactly 1 and its clock is the wall clock; the
timestamp is used for nothing else in the realtime build but dropping a packet older than the
last.

Start: about one start in four on a busy machine never runs its scheduler's gyro task, and so
never answers (link/firmware/sitl_stall.py). Before the flight, until_live paces held packets
until the firmware's PID loop answers one and starts a stalled firmware again.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from quadcosim.contract import VehicleState
from quadcosim.link.firmware.sitl_process import FirmwareError, SitlProcess
from quadcosim.link.firmware.sitl_stall import STALL_CPU_S, main_thread_cpu_s
from quadcosim.link.firmware.sitl_wire import (
    HOST,
    PAUSE_REPLY_S,
    PORT_MOTORS,
    StatePacket,
    pack_rc,
)
from quadcosim.link.simulator.link_stats import summary_ms

FAILSAFE_S = 0.5
"""No motor packet for this long [s] of wall time ends the flight."""
REALTIME_STAMP_STEP_S = 0.05
"""The timestamp step between real-time state packets [s]: above sitl.c's 20 ms, below which
it would re-estimate its clock's rate from each pair of packets (see the module's docstring)."""
STALLED_START_RESTARTS = 8
"""A firmware whose scheduler stalled at start is started again this often before the flight
fails (34 of 129 starts stalled at load 4.2-9.4 here: nine in a row, about 1 in 10^5)."""
OWN_REPLIES_MARGIN = 2
"""Answers beyond the packets sitl.c answers itself that show its PID loop runs: one more
for a gap of PAUSE_REPLY_S the bench did not see (its packets' thread without a core that
long, or stopped), the other the proof. (A live start's first PID loop also sends one motor
packet unasked: a live start shows it in 2-3 ticks here.)"""
NS_PER_S = 1e9


class RealtimePace:
    """Paces the state packets of a free-running firmware to the wall clock's ticks of
    period_s [s] and measures what comes back (see the module's docstring)."""

    def __init__(self, period_s: float, failsafe_s: float = FAILSAFE_S) -> None:
        self.period_s = period_s
        self.failsafe_s = failsafe_s
        self.reset()

    def reset(self) -> None:
        self.ticks = self.late = self.misses = 0
        self.start_s: float | None = None
        self.last: np.ndarray | None = None
        self.last_heard_s = 0.0
        self.worst_late_s = 0.0
        self.flight_ticks = 0
        self._sent_s: float | None = None
        """When the newest state packet went out, None once a motor packet answered it."""
        self._last_sent_s: float | None = None
        """When the newest state packet went out [perf_counter s]."""
        self._fresh = False
        """A motor packet came since the last tick."""
        self._measuring = False
        self.latency_ns: list[float] = []
        self.tick_jitter_ns: list[float] = []

    def exchange(
        self,
        sitl: SitlProcess,
        packet_of: Callable[[float, VehicleState], StatePacket],
        state: VehicleState,
        channels: tuple[int, ...],
        flying: bool,
    ) -> np.ndarray | None:
        """Wait for the next tick (taking in motor packets), send the RC and state packets;
        flying: the outputs to apply (the newest, or the last on a miss), else the newest motor
        packet of this tick or None."""
        self._measuring = flying
        now = time.perf_counter()
        if self.start_s is None:
            self.start_s = self.last_heard_s = now
        tick_s = self.start_s + self.ticks * self.period_s
        self._take_in(sitl, tick_s)
        now = time.perf_counter()
        lateness_s = now - tick_s
        fresh, self._fresh = self._fresh, False
        if flying:
            self.flight_ticks += 1
            self.tick_jitter_ns.append(lateness_s * NS_PER_S)
            if lateness_s > self.period_s:
                self.late += 1
                self.worst_late_s = max(self.worst_late_s, lateness_s)
            if not fresh:
                self.misses += 1
                if now - self.last_heard_s > self.failsafe_s:
                    raise FirmwareError(
                        f"the firmware sent no motor packet to UDP {HOST}:{PORT_MOTORS} for "
                        f"{self.failsafe_s:g} s of real time; log: {sitl.log_path}"
                    )
        stamp_s = self.ticks * REALTIME_STAMP_STEP_S
        self.ticks += 1
        sitl.send_rc(pack_rc(stamp_s, channels))
        sitl.send_state(packet_of(stamp_s, state).pack())
        self._sent_s = self._last_sent_s = time.perf_counter()
        if flying:
            return self.last
        return self.last if fresh else None

    def until_live(
        self,
        sitl: SitlProcess,
        packet_of: Callable[[float, VehicleState], StatePacket],
        state: VehicleState,
        channels: tuple[int, ...],
        timeout_s: float,
        restarts: int = STALLED_START_RESTARTS,
    ) -> int:
        """Pace held packets (not flying) until the firmware's PID loop answers one, so its
        scheduler runs; return how often a firmware whose scheduler stalled (its main thread ran
        STALL_CPU_S of CPU with no answer: link/firmware/sitl_stall.py) was started again.
        Live: OWN_REPLIES_MARGIN more answers than packets sitl.c may answer itself (the first,
        and each sent PAUSE_REPLY_S after the last). FirmwareError after `restarts`
        restarts, or after timeout_s [s] of wall time (a firmware that gets no core does not
        run: it is not restarted)."""
        deadline_s = time.monotonic() + timeout_s
        for made in range(restarts + 1):
            if made:
                sitl.restart()
                self.restarted()
            if self._answers_or_stalls(sitl, packet_of, state, channels, deadline_s):
                return made
        raise FirmwareError(
            f"the firmware's scheduler never ran its PID loop in {restarts + 1} "
            f"starts (each answered no state packet while its main thread ran {STALL_CPU_S:g} s "
            f"of CPU: Betaflight's scheduler stalls when its main thread waits for a core for "
            f"more than a gyro period as it starts, docs/firmware.md); log: {sitl.log_path}"
            f"\n{sitl.log_tail()}"
        )

    def _answers_or_stalls(
        self,
        sitl: SitlProcess,
        packet_of: Callable[[float, VehicleState], StatePacket],
        state: VehicleState,
        channels: tuple[int, ...],
        deadline_s: float,
    ) -> bool:
        """Pace held packets to this start of the firmware until its PID loop answers one
        (True) or its scheduler stalled (False); FirmwareError past deadline_s [monotonic s]."""
        cpu_s = main_thread_cpu_s(sitl.pid)
        answered = own_replies = packets = 0
        sent_s: float | None = None
        while answered < own_replies + OWN_REPLIES_MARGIN:
            if time.monotonic() > deadline_s:
                raise FirmwareError(
                    f"the firmware's PID loop answered none of {packets} state packets (to "
                    f"UDP {PORT_MOTORS}: {answered}, sitl.c's own at most) in time (its main "
                    f"thread ran "
                    f"{main_thread_cpu_s(sitl.pid) - cpu_s:.3f} s of CPU); log: "
                    f"{sitl.log_path}\n{sitl.log_tail()}"
                )
            fresh = self.exchange(sitl, packet_of, state, channels, flying=False) is not None
            answered += fresh
            packets += 1
            assert self._last_sent_s is not None
            if sent_s is None or self._last_sent_s - sent_s > PAUSE_REPLY_S:
                own_replies += 1  # sitl.c's packets' thread may answer this one itself
            sent_s = self._last_sent_s
            if not fresh and main_thread_cpu_s(sitl.pid) - cpu_s > STALL_CPU_S:
                return False
        return True

    def restarted(self) -> None:
        """After the firmware was started again: the ticks go on from now (no burst of the
        ticks its start took)."""
        now = time.perf_counter()
        self.start_s = now - self.ticks * self.period_s
        self.last_heard_s = now
        self._sent_s = self._last_sent_s = None
        self._fresh = False

    def _take_in(self, sitl: SitlProcess, until_s: float) -> None:
        """Motor packets until until_s [perf_counter s] (and any already queued), each timed
        as it arrives."""
        while True:
            left_s = until_s - time.perf_counter()
            outputs = sitl.receive(max(left_s, 0.0))
            if outputs is None:
                return
            arrived_s = time.perf_counter()
            self.last, self.last_heard_s, self._fresh = outputs, arrived_s, True
            if self._sent_s is not None and self._measuring:
                self.latency_ns.append((arrived_s - self._sent_s) * NS_PER_S)
                self._sent_s = None

    def report(self) -> dict[str, Any]:
        """The flight's real-time measurements (durations in ms, as the UDP link's)."""
        return {
            "firmware_period_s": self.period_s,
            "packets": self.ticks,
            "flight_ticks": self.flight_ticks,
            "late_packets": self.late,
            "worst_late_ms": self.worst_late_s * 1e3,
            "motor_misses": self.misses,
            "state_to_motor_latency_ms": summary_ms(self.latency_ns),
            "tick_jitter_ms": summary_ms(self.tick_jitter_ns),
        }
