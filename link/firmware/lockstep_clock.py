"""The lockstep clock: our preloaded library (c/lockstep_clock.c) that runs the SITL's main loop
on the bench's packets' time, built with gcc into the cache on first use.

The lockstep build of Betaflight's SITL runs one PID loop per state packet, but its scheduler
reads the wall clock (sitl.c's micros() is the monotonic clock scaled by its packet-rate
estimate) and its main loop sleeps 50 us of wall time per pass, so which of its tasks run
between two packets, and how long an answer takes, changed with the machine's load. Preloaded
(LD_PRELOAD) into the flight's SITL process, the library replaces the C library's
clock_gettime, nanosleep, sendto, recvfrom and select there: the main loop's time moves only
as it runs, it stops after each motor packet until the next state packet (and the RC packet of
its time) is taken in whole, and those are written only while it is stopped, one of each per
stop (a bench ahead cannot fold two packets into one PID loop). Two flights are
then the same bit for bit, and no answer waits on a sleep (docs/firmware.md, "Lockstep").

It is quadcosim's code (no line of Betaflight's), like libfaketime a library of C-library
functions a program finds first; Betaflight's sources are built unchanged.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
from importlib import resources
from pathlib import Path

from quadcosim.cache import file_digest, is_intact, write_checksum
from quadcosim.link.firmware.sitl_build import (
    FirmwareBuildError,
    check_tools,
    compiler_version,
    firmware_cache,
)

SOURCE_NAME = "lockstep_clock.c"
GCC_FLAGS = ("-O2", "-shared", "-fPIC", "-Wall", "-Wextra", "-Werror", "-pthread")
COMPILE_TIMEOUT_S = 120.0


def clock_source() -> Path:
    return Path(str(resources.files("quadcosim.link.firmware") / "c" / SOURCE_NAME))


def clock_library() -> Path:
    """The compiled library in the cache (keyed by its source, flags and gcc's version line),
    compiled if missing; FirmwareBuildError with gcc's output when it does not compile, or
    when the cache's path holds a space or colon (LD_PRELOAD could not name it)."""
    source = clock_source()
    digest = hashlib.sha256()
    digest.update(file_digest(source).encode())
    digest.update(" ".join(GCC_FLAGS).encode())
    digest.update(compiler_version().encode())
    library = firmware_cache() / f"lockstep_clock-{digest.hexdigest()[:16]}.so"
    if any(c.isspace() or c == ":" for c in str(library)):  # LD_PRELOAD's separators
        raise FirmwareBuildError(
            f"the lockstep clock cannot be preloaded from {library}: LD_PRELOAD splits paths "
            "at spaces and colons; point QUADCOSIM_CACHE_DIR at a folder without them"
        )
    if is_intact(library):
        return library
    check_tools(("gcc",))
    partial = library.with_name(library.name + ".partial")
    command = ["gcc", *GCC_FLAGS, "-o", str(partial), str(source), "-ldl"]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=COMPILE_TIMEOUT_S)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise FirmwareBuildError(f"could not compile the lockstep clock ({error})") from error
    if done.returncode != 0:
        raise FirmwareBuildError(
            f"the lockstep clock {source} did not compile (`{' '.join(command)}` exit code "
            f"{done.returncode}):\n{done.stderr.strip()}"
        )
    shutil.move(partial, library)
    write_checksum(library)
    return library
