"""An --out folder owned by one run: locked, checked writable, cleaned of what an earlier run of
ours wrote there, every file written atomically.

    with ResultFolder(out) as folder:      # locks, checks, cleans; InputError / SetupError
        folder.write_json("result.json", document)
        path = folder.claim("run.tlog")      # for a file someone else writes (the link)

A second run into a locked folder fails at once. The manifest (MANIFEST_FILE) lists every file
a run of ours wrote; the next run removes exactly those before it writes, and touches nothing
else in the folder. A file is written to a temporary name beside it, then renamed, so a reader
(or a killed run) never leaves half a file under the real name.
"""

from __future__ import annotations

import fcntl
import json
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from quadcosim.errors import InputError, SetupError
from quadcosim.scenarios.output.outputs import json_text, write_atomically
from quadcosim.small_file import read_small_file

LOCK_FILE = ".quadcosim.lock"
MANIFEST_FILE = ".quadcosim-manifest.json"
MAX_MANIFEST_BYTES = 16 << 20
"""A manifest is at most 16 MiB (one lists a run's few file names)."""


class ResultFolder:
    """The folder a run writes into; use as a context manager (locked while inside)."""

    def __init__(self, path: Path | str, *, keep_earlier: bool = False) -> None:
        """keep_earlier: keep what an earlier run wrote (a campaign that --resume continues)."""
        if str(path).strip() == "":
            raise InputError("--out must name a folder, got an empty string")
        self.path = Path(path)
        self.keep_earlier = keep_earlier
        self._lock: IO[str] | None = None
        self._files: list[str] = []

    def __enter__(self) -> ResultFolder:
        self.open()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def open(self) -> None:
        """Create the folder, check it is writable, lock it, remove our earlier files (unless
        keep_earlier)."""
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            probe = tempfile.TemporaryFile(dir=self.path)
            probe.close()
        except OSError as error:
            raise SetupError(f"cannot write into {self.path}: {error.strerror}") from None
        lock = (self.path / LOCK_FILE).open("a+", encoding="utf-8")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            raise SetupError(f"{self.path} is in use by another quadcosim run") from None
        self._lock = lock
        if self.keep_earlier:
            self._files = _read_manifest(self.path / MANIFEST_FILE)
        else:
            self._remove_earlier_files()
            self._files = []
        self._write_manifest()

    def close(self) -> None:
        """Release the lock; safe to call twice."""
        if self._lock is not None:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()
            self._lock = None

    def claim(self, relative: str | Path) -> Path:
        """The path of a file this run will write (listed in the manifest before it exists)."""
        if self._lock is None:
            raise RuntimeError(f"ResultFolder {self.path} is not open")
        name = Path(relative).as_posix()
        if name not in self._files:
            self._files.append(name)
            self._write_manifest()
        target = self.path / name
        target.parent.mkdir(parents=True, exist_ok=True)
        return target

    def write(self, relative: str | Path, writer: Callable[[Path], None]) -> Path:
        """writer(temporary path) writes the file; it is then renamed into place atomically."""
        target = self.claim(relative)
        return write_atomically(target, writer)

    def write_text(self, relative: str | Path, text: str) -> Path:
        return self.write(relative, lambda tmp: tmp.write_text(text, encoding="utf-8"))

    def write_json(self, relative: str | Path, document: Any) -> Path:
        """Strict JSON (NaN written as null), indented."""
        return self.write_text(relative, json_text(document))

    def _remove_earlier_files(self) -> None:
        for name in _read_manifest(self.path / MANIFEST_FILE):
            target = (self.path / name).resolve()
            if self.path.resolve() in target.parents and target.is_file():
                target.unlink()

    def _write_manifest(self) -> None:
        text = json.dumps({"written_by": "quadcosim", "files": self._files}, indent=1) + "\n"
        write_atomically(
            self.path / MANIFEST_FILE, lambda tmp: tmp.write_text(text, encoding="utf-8")
        )


def _read_manifest(path: Path) -> list[str]:
    """The files a manifest lists (none when it is missing, unreadable or not a manifest: not a
    regular file, e.g. a FIFO that would block, over MAX_MANIFEST_BYTES, or JSON nested past
    the parser's recursion limit)."""
    try:
        data = read_small_file(path, MAX_MANIFEST_BYTES, "manifest", "a JSON file")
        files = json.loads(data.decode("utf-8")).get("files", [])
    except (InputError, ValueError, AttributeError, RecursionError):
        return []
    return [name for name in files if isinstance(name, str)] if isinstance(files, list) else []
