"""An FMU's zip archive as an input boundary: its member table is checked before anything is read
from it or written (check_archive), and it is unpacked into a fresh temporary folder within
those limits (unpack_fmu), which a failure never leaves behind (docs/own-plant.md, "What is
checked").

A member name must be a relative path inside the FMU: parts separated by "/", none empty, "." or
"..", no backslash, colon or NUL (a trailing "/" marks a folder), and no name twice. The archive
may hold at most UnpackLimits.max_members members and unpack to at most
UnpackLimits.max_unpacked_bytes; both come from the environment (MAX_UNPACKED_MB_ENV,
MAX_MEMBERS_ENV) with documented defaults. The sizes are the member table's: zipfile never
unpacks a member past the size its header declares.
"""

from __future__ import annotations

import lzma
import os
import re
import shutil
import struct
import tempfile
import zipfile
import zlib
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from quadcosim.errors import InputError
from quadcosim.limits import Limit

MAX_UNPACKED_MB_ENV = "QUADCOSIM_FMU_MAX_UNPACKED_MB"
MAX_MEMBERS_ENV = "QUADCOSIM_FMU_MAX_MEMBERS"
DEFAULT_MAX_UNPACKED_MB = 500
"""MB (10^6 bytes): far above a plant FMU (ours unpacks to about 0.1 MB, a PythonFMU one to a
few MB), far below what fills a temporary folder."""
DEFAULT_MAX_MEMBERS = 10_000
MB = 1_000_000
LIMITS = {MAX_UNPACKED_MB_ENV: Limit(0.0, 1e6, "MB", low_open=True), MAX_MEMBERS_ENV: Limit(1, 1e7)}
"""The range of each environment variable's value."""
UNPACK_PREFIX = "quadcosim-fmu-"
"""How the temporary folder of an unpacked FMU is named (in tempfile's folder, $TMPDIR)."""
ARCHIVE_ERRORS = (
    OSError,
    EOFError,
    RuntimeError,  # an encrypted member
    NotImplementedError,  # a compression method zipfile lacks
    ValueError,
    struct.error,
    zipfile.BadZipFile,
    zlib.error,
    lzma.LZMAError,
)
"""What zipfile raises for a damaged archive or member."""
_BAD_PART = re.compile(r"[\\:\x00]")


@dataclass(frozen=True)
class UnpackLimits:
    """How much an FMU may unpack to: max_unpacked_bytes in all, max_members members."""

    max_unpacked_bytes: int = DEFAULT_MAX_UNPACKED_MB * MB
    max_members: int = DEFAULT_MAX_MEMBERS

    @classmethod
    def from_environment(cls, environ: Mapping[str, str] = os.environ) -> UnpackLimits:
        """The limits of $QUADCOSIM_FMU_MAX_UNPACKED_MB (MB, may be fractional) and
        $QUADCOSIM_FMU_MAX_MEMBERS, the defaults where unset or empty; InputError for a bad
        value."""
        size_mb = _environment_number(environ, MAX_UNPACKED_MB_ENV, DEFAULT_MAX_UNPACKED_MB)
        members = _environment_number(environ, MAX_MEMBERS_ENV, DEFAULT_MAX_MEMBERS)
        if members != int(members):
            raise InputError(f"${MAX_MEMBERS_ENV} = {environ[MAX_MEMBERS_ENV]!r} must be whole")
        return cls(round(size_mb * MB), int(members))


def _environment_number(environ: Mapping[str, str], name: str, default: float) -> float:
    text = environ.get(name, "")
    if not text:  # unset or empty, as for $QUADCOSIM_CACHE_DIR
        return default
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    problem = LIMITS[name].violation(value)
    if problem:
        raise InputError(f"${name} = {text!r} {problem} (unset: {default:,})")
    return value


def check_archive(fmu_path: Path | str, limits: UnpackLimits | None = None) -> None:
    """Raise a one-line InputError naming the FMU unless it is a zip archive whose member table
    keeps the rules above (limits: default from the environment)."""
    with _checked(Path(fmu_path), limits):
        pass


def read_member(fmu_path: Path | str, name: str) -> bytes:
    """The bytes of one member of a checked archive; InputError if it lacks it or it is
    damaged."""
    path = Path(fmu_path)
    with _checked(path, None) as (archive, _):
        try:
            return archive.read(name)
        except KeyError:
            raise InputError(f"{path}: has no {name}") from None
        except ARCHIVE_ERRORS as error:
            raise InputError(f"{path}: cannot unpack {name}: {_detail(error)}") from None


def unpack_fmu(fmu_path: Path | str, limits: UnpackLimits | None = None) -> Path:
    """Unpack a checked FMU into a new temporary folder (UNPACK_PREFIX…, in $TMPDIR) and return
    it; the caller removes it. On any failure the folder is removed and the error (InputError
    naming the FMU and the member, for a bad archive) raised."""
    path = Path(fmu_path)
    with _checked(path, limits) as (archive, members):
        root = Path(tempfile.mkdtemp(prefix=UNPACK_PREFIX)).resolve()
        try:
            for member in members:
                _unpack_member(path, archive, member, root)
        except BaseException:
            shutil.rmtree(root, ignore_errors=True)
            raise
    return root


@contextmanager
def _checked(
    path: Path, limits: UnpackLimits | None
) -> Iterator[tuple[zipfile.ZipFile, list[zipfile.ZipInfo]]]:
    """The open archive and its members, checked (limits: default from the environment)."""
    try:
        archive = zipfile.ZipFile(path)
    except FileNotFoundError:
        raise InputError(f"{path}: no such FMU file") from None
    except ARCHIVE_ERRORS as error:
        raise InputError(f"{path}: not an FMU (a zip archive): {_detail(error)}") from None
    with archive:
        yield archive, _checked_members(path, archive, limits or UnpackLimits.from_environment())


def _checked_members(
    path: Path, archive: zipfile.ZipFile, limits: UnpackLimits
) -> list[zipfile.ZipInfo]:
    members = archive.infolist()
    if len(members) > limits.max_members:
        raise InputError(
            f"{path}: has {len(members)} members, more than the limit of {limits.max_members} "
            f"(${MAX_MEMBERS_ENV} raises it)"
        )
    total_bytes = sum(member.file_size for member in members)
    if total_bytes > limits.max_unpacked_bytes:
        raise InputError(
            f"{path}: unpacks to {total_bytes / MB:.1f} MB, more than the limit of "
            f"{limits.max_unpacked_bytes / MB:g} MB (${MAX_UNPACKED_MB_ENV} raises it)"
        )
    seen: set[str] = set()
    for member in members:
        name = member.filename.removesuffix("/")
        parts = name.split("/")
        if any(part in ("", ".", "..") or _BAD_PART.search(part) for part in parts):
            raise InputError(
                f"{path}: member {member.filename!r} is not a relative path inside the FMU"
            )
        if name in seen:
            raise InputError(f"{path}: member {member.filename!r} is in it twice")
        seen.add(name)
    return members


def _unpack_member(
    path: Path, archive: zipfile.ZipFile, member: zipfile.ZipInfo, root: Path
) -> None:
    target = root / member.filename.removesuffix("/")
    try:
        if member.is_dir():
            target.mkdir(parents=True, exist_ok=True)
            return
        target.parent.mkdir(parents=True, exist_ok=True)
        with archive.open(member) as source, open(target, "xb") as copy:
            shutil.copyfileobj(source, copy)
    except ARCHIVE_ERRORS as error:
        raise InputError(
            f"{path}: cannot unpack member {member.filename!r}: {_detail(error)}"
        ) from None


def _detail(error: BaseException) -> str:
    """The error's own words on one line, without a path of our temporary folder."""
    if isinstance(error, OSError) and error.strerror:
        return error.strerror
    text = str(error).splitlines()
    return text[0] if text else type(error).__name__
