"""How the SITL process starts: the child's set-up before exec and the command's prefix."""

from __future__ import annotations

import ctypes
import shutil
import signal

PR_SET_PDEATHSIG = 1
PR_SET_TIMERSLACK = 29
TIMER_SLACK_NS = 1000
"""The firmware's timer slack [ns]: its main loop's 50 us sleep (main.c) is 50 us, not the
Linux default's 50 us more (docs/firmware.md, "Real time")."""


def die_with_parent() -> None:
    """In the child before exec: SIGTERM when the bench dies; SIGINT's default back; a timer
    slack of TIMER_SLACK_NS (its threads inherit it, across exec too)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    libc.prctl(PR_SET_TIMERSLACK, TIMER_SLACK_NS)


def line_buffered() -> list[str]:
    """`stdbuf -oL` where there is one: the firmware's log is whole up to its last line."""
    path = shutil.which("stdbuf")
    return [] if path is None else [path, "-oL"]
