"""Telemetry log (.tlog): every MAVLink packet of a run, as pymavlink's tools read it.

Record format (the one mavutil.mavlink_connection('run.tlog') and mavlogdump.py read): for each
packet, an 8-byte big-endian unsigned timestamp in microseconds since the Unix epoch, then the
raw packet bytes exactly as sent or received (signature included).
"""

from __future__ import annotations

import struct
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from quadcosim.units import NS_PER_US

_TIMESTAMP = struct.Struct(">Q")


def unix_time_us() -> int:
    """Wall-clock time in µs since the Unix epoch."""
    return time.time_ns() // NS_PER_US


class TlogWriter:
    """Appends timestamped packets to a .tlog file; open() creates/truncates it.

    clock_us: the timestamp source (µs since the epoch); thread-safe record().
    Use as a PacketRecorder for MavlinkEndpoint.
    """

    def __init__(self, path: str | Path, clock_us: Callable[[], int] = unix_time_us) -> None:
        self.path = Path(path)
        self.clock_us = clock_us
        self.records_written = 0
        self._file: BinaryIO | None = None
        self._lock = threading.Lock()

    def open(self) -> None:
        """Create (or truncate) the file."""
        if self._file is not None:
            raise RuntimeError(f"tlog {str(self.path)!r} is already open")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")

    def record(self, packet: bytes, time_us: int | None = None) -> None:
        """Append one packet stamped time_us (default: clock_us())."""
        stamp = self.clock_us() if time_us is None else time_us
        if not 0 <= stamp < 2**64:
            raise ValueError(f"tlog timestamp must be in [0, 2**64) µs, got {stamp}")
        with self._lock:
            if self._file is None:
                raise RuntimeError(f"tlog {str(self.path)!r} is not open; call open() first")
            self._file.write(_TIMESTAMP.pack(stamp))
            self._file.write(packet)
            self.records_written += 1

    def flush(self) -> None:
        with self._lock:
            if self._file is not None:
                self._file.flush()

    def close(self) -> None:
        """Flush and close; safe to call twice."""
        with self._lock:
            if self._file is not None:
                self._file.close()
                self._file = None

    def __enter__(self) -> TlogWriter:
        self.open()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
