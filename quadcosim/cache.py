"""Where quadcosim keeps built artefacts (the FMU, fuzzy lookup tables) between runs."""

from __future__ import annotations

import os
from pathlib import Path

CACHE_ENV_VAR = "QUADCOSIM_CACHE_DIR"


def cache_dir() -> Path:
    """The cache folder: $QUADCOSIM_CACHE_DIR, else $XDG_CACHE_HOME/quadcosim, else
    ~/.cache/quadcosim.

    Created if missing. Entries are named by a hash of what they were built from, so a stale
    entry is never reused and deleting the folder is always safe.
    """
    override = os.environ.get(CACHE_ENV_VAR)
    if override:
        path = Path(override)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        path = Path(base) / "quadcosim"
    path.mkdir(parents=True, exist_ok=True)
    return path
