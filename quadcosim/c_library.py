"""Small C libraries compiled at first use with the system C compiler into quadcosim's cache
(the compiled step, the link's step codec): $CC, the cache, a checksum beside the entry, as the
plant FMU is built (fmu/build.py). Each library's users load it with ctypes and fall back to
their Python reference when it cannot be built (CLibraryUnavailable says why)."""

from __future__ import annotations

import hashlib
import os
import platform
import shlex
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from quadcosim.cache import cache_dir, is_intact, write_checksum

WARNING_FLAGS = ("-Wall", "-Wextra", "-Wpedantic", "-Werror")
LIBRARY_FLAGS = ("-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", *WARNING_FLAGS)
"""As the FMU's (fmu/build.py); a library adds its own (e.g. -ffp-contract=off)."""


class CLibraryUnavailable(RuntimeError):
    """A C library could not be built; the message names the compiler command and why."""


def compiler() -> list[str]:
    """The C compiler command: $CC (shell words), else `cc`."""
    return shlex.split(os.environ.get("CC", "cc"))


def library_path(prefix: str, files: Sequence[Path], flags: Sequence[str]) -> Path:
    """The cache entry of the library built from files (sources and headers) with flags by
    this compiler on this machine: prefix, then a hash of all of them."""
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.read_bytes())
    digest.update(" ".join([*compiler(), *flags, platform.machine()]).encode())
    suffix = ".dylib" if sys.platform == "darwin" else ".so"
    return cache_dir() / f"{prefix}{digest.hexdigest()[:16]}{suffix}"


def build_library(
    prefix: str, sources: Sequence[Path], headers: Sequence[Path], flags: Sequence[str]
) -> Path:
    """The cached library of sources (with headers, and libm), compiled first if missing or
    corrupt; CLibraryUnavailable naming the compiler command and its first error line."""
    path = library_path(prefix, [*sources, *headers], flags)
    if is_intact(path):
        return path
    handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    os.close(handle)
    command = [*compiler(), *flags, *(str(source) for source in sources), "-o", tmp, "-lm"]
    try:
        try:
            result = subprocess.run(command, capture_output=True, text=True, check=False)
        except OSError as error:
            raise CLibraryUnavailable(f"C compiler {command[0]!r} not found: {error}") from None
        if result.returncode != 0:
            first = (result.stderr.strip().splitlines() or ["no output"])[0]
            raise CLibraryUnavailable(f"{shlex.join(command[:1])} failed: {first}")
        os.replace(tmp, path)  # atomic: a concurrent process never loads half a library
    finally:
        Path(tmp).unlink(missing_ok=True)
    write_checksum(path)
    return path
