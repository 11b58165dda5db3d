"""The SITL's fixed ports, held by one firmware flight at a time: a lock file of the machine's.

Betaflight's SITL binds fixed ports (sitl_wire.FIRMWARE_PORTS), so two firmware flights on one
machine take turns: the first holds an exclusive flock on the lock file (its pid written in it),
the next waits, bounded by PORTS_WAIT_S, then fails naming the holder (a stuck flight, or this
very process having left a firmware flight open) instead of waiting for ever. The ports are the
machine's, so the lock is too (ports_lock_path: the system's temporary folder, not quadcosim's
cache: two caches on one machine, say a CI run's and a user's, once took different locks for the
same ports, and a SITL failed to bind its CLI port).
"""

from __future__ import annotations

import fcntl
import logging
import os
import tempfile
import time
from pathlib import Path

from quadcosim.errors import SetupError

PORTS_WAIT_S = 600.0
"""How long a firmware flight waits for another to free the ports [s]: far beyond one flight
(a 20 s figure-8 takes about 7 s of wall time in lockstep), short of a hang."""
POLL_S = 0.1
LOCK_NAME = "quadcosim-sitl-ports.lock"
LOG = logging.getLogger("quadcosim.link.firmware")


class PortsBusy(SetupError):
    """Another firmware flight held the SITL's ports for longer than the wait."""


def ports_lock_path() -> Path:
    """The machine's lock file for the SITL's ports (whatever QUADCOSIM_CACHE_DIR says)."""
    return Path(tempfile.gettempdir()) / LOCK_NAME


def take_ports(path: Path, ports: tuple[int, ...], wait_s: float = PORTS_WAIT_S) -> int:
    """Hold the lock file at `path` for the SITL's `ports`, waiting at most wait_s [s] (saying so
    once, naming the holder's pid) while another flight holds it; returns the open handle that
    holds it (closing it frees the ports). A lock file another user made is locked read-only
    (without this process's pid in it)."""
    try:
        handle, writable = os.open(path, os.O_RDWR | os.O_CREAT, 0o666), True
    except PermissionError:
        handle, writable = os.open(path, os.O_RDONLY), False
    try:
        _lock(handle, path, ", ".join(str(port) for port in ports), wait_s)
    except BaseException:
        os.close(handle)
        raise
    if writable:
        os.ftruncate(handle, 0)
        os.pwrite(handle, str(os.getpid()).encode(), 0)
    return handle


def _lock(handle: int, path: Path, ports: str, wait_s: float) -> None:
    if _try_lock(handle):
        return
    holder = os.pread(handle, 64, 0).decode(errors="replace").strip() or "?"
    who = f"pid {holder}" + (" (this process itself)" if holder == str(os.getpid()) else "")
    LOG.warning(
        "waiting for the firmware flight of %s to end: the SITL's ports %s are fixed at compile "
        "time, so firmware flights fly one at a time",
        who,
        ports,
    )
    deadline = time.monotonic() + wait_s
    while not _try_lock(handle):
        if time.monotonic() >= deadline:
            raise PortsBusy(
                f"the firmware flight of {who} held the SITL's ports {ports} for more than "
                f"{wait_s:g} s ({path}): end it, or fly firmware flights one at a time"
            )
        time.sleep(POLL_S)


def _try_lock(handle: int) -> bool:
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True
