"""Results that travel as files: a finish that spools each RunResult into a private folder.

A result (its record is about 1 MB) crosses from a worker process as a file, the pipe carrying
only its name: the parent's threads then do not queue for the GIL over a megabyte of pipe reads
while it draws, and a worker killed mid-write leaves only a partial file nobody reads.
"""

from __future__ import annotations

import functools
import os
import pickle
import shutil
import tempfile
import uuid
from pathlib import Path
from typing import TYPE_CHECKING, Any

from quadcosim.scenarios.executor.flight_spec import FlightSpec
from quadcosim.scenarios.executor.landed import Finish

if TYPE_CHECKING:
    from quadcosim.scenarios.flight.fly import RunResult


class ResultSpool:
    """A private folder for the duration of a `with`: `finish` spools a result there (in the
    worker), `load(name)` reads it back in the parent (and removes the file)."""

    def __init__(self, prefix: str = "quadcosim-spool-") -> None:
        self.prefix = prefix
        self.folder: Path | None = None

    def __enter__(self) -> ResultSpool:
        self.folder = Path(tempfile.mkdtemp(prefix=self.prefix))
        return self

    def __exit__(self, *exc: object) -> None:
        if self.folder is not None:
            shutil.rmtree(self.folder, ignore_errors=True)

    @property
    def finish(self) -> Finish[str]:
        """The finish to pass to an executor: the result's file name (the flight's error
        raised)."""
        return functools.partial(spool_result, str(self.folder))

    def load(self, name: str) -> RunResult:
        path = Path(name)
        result = pickle.loads(path.read_bytes())  # our own worker wrote it, in our own folder
        path.unlink()
        return result


def spool_result(folder: str, spec: FlightSpec, flown: Any, worker: str) -> str:
    """Pickle the RunResult `flown` into `folder`, atomically; returns the file's path. Raises
    `flown` if the flight raised."""
    if isinstance(flown, Exception):
        raise flown
    path = Path(folder) / f"{uuid.uuid4().hex}.pickle"
    partial = path.with_suffix(".partial")
    partial.write_bytes(pickle.dumps(flown, protocol=pickle.HIGHEST_PROTOCOL))
    os.replace(partial, path)
    return str(path)
