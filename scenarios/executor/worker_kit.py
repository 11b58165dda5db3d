"""What a worker elsewhere needs to fly: the plant FMU's bytes, the fuzzy table, the version."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from quadcosim import __version__
from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.fmu.build import ensure_fmu


@dataclass(frozen=True)
class WorkerKit:
    """Built once by the client and shipped to every worker (a spawned process's arguments, a
    Dask worker plugin), so workers build nothing and read no cache."""

    fmu_bytes: bytes
    fuzzy: FuzzyTable
    version: str = __version__
    given_fmu: Path | None = None
    """The plant FMU the client was given (None: ours): what results name (result.json's
    "plant"), whatever copy of it a worker flies."""

    @classmethod
    def build(cls, fmu_path: Path | None = None) -> WorkerKit:
        """The kit of this installation with our FMU, or the plant FMU at fmu_path (compiles
        ours and builds the table on first use)."""
        path = Path(fmu_path) if fmu_path is not None else ensure_fmu()
        given = Path(fmu_path) if fmu_path is not None else None
        return cls(path.read_bytes(), FuzzyTable.load_or_build(), given_fmu=given)
