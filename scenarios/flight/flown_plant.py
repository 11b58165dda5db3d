"""Which plant FMU a flight flew, as result.json records it (its "plant" key)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from quadcosim.cache import file_digest
from quadcosim.fmu.build import ensure_fmu


def plant_identity(given_fmu: Path | None) -> dict[str, Any]:
    """{"fmu": absolute path, "sha256": SHA-256 of its bytes (hex), "ours": bool} of the plant
    FMU given to fly (--plant-fmu, `[plant] fmu`, fmu_path=, an open Plant's path) or, for None,
    of our Quadrotor FMU as built from this checkout's sources (its cache entry, named by their
    hash). "ours" says which of the two: a copy of our FMU given by path counts as given."""
    path = Path(given_fmu) if given_fmu is not None else ensure_fmu()
    return {"fmu": str(path.resolve()), "sha256": file_digest(path), "ours": given_fmu is None}
