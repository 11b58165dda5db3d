"""Read a small file a user names (a scenario, a campaign, a signing key) without surprises."""

from __future__ import annotations

import stat
from pathlib import Path

from quadcosim.errors import InputError


def read_small_file(
    path: Path, max_bytes: int, what: str, expected: str, error: type[InputError] = InputError
) -> bytes:
    """The bytes of the regular file `path`, at most max_bytes of them: never a FIFO or a
    device, which could block or never end (`/dev/zero`). `what` names the kind of file and
    `expected` what it should be, in the one-line errors ("k.key: not a regular file (a
    signing key is a file of 32 bytes)")."""
    try:
        status = path.stat()
    except FileNotFoundError:
        raise error(f"{path}: no such {what} file") from None
    except OSError as exc:
        raise error(f"{path}: cannot read the file ({exc.strerror})") from None
    if not stat.S_ISREG(status.st_mode):
        raise error(f"{path}: not a regular file (a {what} is {expected})")
    if status.st_size > max_bytes:
        raise error(
            f"{path}: {status.st_size} bytes, more than a {what} file may have ({max_bytes} bytes)"
        )
    try:
        with path.open("rb") as stream:
            return stream.read(max_bytes + 1)[:max_bytes]
    except OSError as exc:
        raise error(f"{path}: cannot read the file ({exc.strerror})") from None
