"""Where quadcosim keeps built artefacts (the FMU, fuzzy lookup tables) between runs."""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

CACHE_ENV_VAR = "QUADCOSIM_CACHE_DIR"


def cache_dir() -> Path:
    """The cache folder: $QUADCOSIM_CACHE_DIR, else $XDG_CACHE_HOME/quadcosim, else
    ~/.cache/quadcosim.

    Created if missing. Entries are named by a hash of what they were built from, so a stale
    entry is never reused and deleting the folder is always safe; each carries a checksum
    (`is_intact`), so a corrupt one is rebuilt.
    """
    override = os.environ.get(CACHE_ENV_VAR)
    if override:
        path = Path(override)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        path = Path(base) / "quadcosim"
    path.mkdir(parents=True, exist_ok=True)
    return path


CHECKSUM_SUFFIX = ".sha256"
"""Beside every cache entry: the SHA-256 of its bytes, written after the entry is complete."""


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes, hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def checksum_path(path: Path) -> Path:
    return path.with_name(path.name + CHECKSUM_SUFFIX)


def write_checksum(path: Path) -> None:
    """Record the entry's checksum (atomically: a reader sees the old one or the new one)."""
    target = checksum_path(path)
    handle, tmp = tempfile.mkstemp(dir=target.parent, prefix=target.name, suffix=".tmp")
    with os.fdopen(handle, "w", encoding="ascii") as stream:
        stream.write(file_digest(path) + "\n")
    os.replace(tmp, target)


def is_intact(path: Path) -> bool:
    """Whether a cache entry exists and still has the checksum written when it was made (a
    truncated or overwritten entry, or one without a checksum, is not: rebuild it)."""
    try:
        expected = checksum_path(path).read_text(encoding="ascii").strip()
        return file_digest(path) == expected
    except OSError:
        return False
