"""A Betaflight SITL whose scheduler never runs its gyro task, told from one that waits for a
core (docs/firmware.md, "Real time"): by the CPU time its main thread spends without an answer.

Off the lockstep clock, on a busy machine, about one start in four (34 of 129 with two busy
loops on 2 cores, load 4.2-9.4) never runs its gyro, filter, PID or RX check: its `tasks` show
them at 0 Hz while the other tasks and the CLI run, and no state packet is ever answered.

The cause is Betaflight's scheduler (scheduler.c, `scheduler()`). It runs the gyro task on a
pass that comes at most one gyro period (125 us) after its slot, or within
`schedLoopStartCycles` before it. A later pass moves its target by whole periods past now, so
1-125 us are left before the slot; the target's base, lastTargetCycles, moves only when the
gyro runs, so every later pass is moved the same way. `schedLoopStartCycles` starts at 1 us
and grows by 1 us per gyro run (to 12 us). A main thread that waits for a core more than
125 us between schedulerInit() and its first gyro run therefore never runs the gyro again: the
window it waits for, under 1 us before the slot, cannot be hit. gdb on 15 stalled starts here
showed lastTargetCycles still at schedulerInit's time, schedLoopStartCycles 1 and
pidUpdateCounter 0.

Nothing from outside moves that base, so the bench starts the firmware again. A firmware
waiting for a core answers nothing either, for as long as it waits; what it does not do is
run. A stalled main thread keeps running its other tasks and 50 us sleeps: 75-175 ms of CPU
per second of wall time here. A live one answered a state packet within 1.1 ms of its main
thread's CPU time from the first paced packet, and 3.8 ms was the largest gap between two
answers (15 starts at load 7-8).
"""

from __future__ import annotations

import os
from pathlib import Path

STALL_CPU_S = 0.05
"""CPU time [s] of the firmware's main thread with no answer that marks its scheduler stalled:
13 times the largest gap a live one showed (3.8 ms), reached by a stalled one in 0.3-0.7 s
of wall time (see the module's docstring)."""
NS_PER_S = 1e9


def main_thread_cpu_s(pid: int) -> float:
    """CPU time [s] the main thread of process `pid` has run (Linux: its schedstat, in ns; its
    stat's utime + stime, in clock ticks, where the kernel has no schedstat). OSError when
    the process is gone."""
    task = Path(f"/proc/{pid}/task/{pid}")
    try:
        return int((task / "schedstat").read_text().split()[0]) / NS_PER_S
    except FileNotFoundError:
        if not task.exists():
            raise
    fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
