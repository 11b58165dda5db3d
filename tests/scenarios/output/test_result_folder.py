"""An --out folder's manifest read back (scenarios/output/result_folder.py): one that is not a
manifest quadcosim wrote counts as none, whatever it is; opening the folder never blocks on it
or ends in a traceback (probes of issue 24, round 4)."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

from quadcosim.scenarios.output.result_folder import MANIFEST_FILE, ResultFolder

OPEN_WAIT_S = 60.0
"""How long a test waits for a folder to open: it opens in milliseconds; this bound only turns
the old failure (open blocked for ever on a FIFO) into a failing test instead of a hung run."""


def opened_within(folder: Path, keep_earlier: bool) -> BaseException | None:
    """Open and close ResultFolder(folder) in a thread: None if it did, else what it raised;
    fails the test if it is still blocked after OPEN_WAIT_S (then unblocks it)."""
    outcome: list[BaseException | None] = []

    def open_folder() -> None:
        try:
            with ResultFolder(folder, keep_earlier=keep_earlier):
                outcome.append(None)
        except BaseException as error:  # noqa: BLE001 - handed to the test
            outcome.append(error)

    thread = threading.Thread(target=open_folder, daemon=True)
    thread.start()
    thread.join(OPEN_WAIT_S)
    if thread.is_alive():
        manifest = folder / MANIFEST_FILE
        os.close(os.open(manifest, os.O_WRONLY | os.O_NONBLOCK))  # lets a blocked open return
        thread.join(OPEN_WAIT_S)
        pytest.fail(f"ResultFolder({folder}) was still opening after {OPEN_WAIT_S} s")
    return outcome[0]


@pytest.mark.parametrize("keep_earlier", [True, False], ids=["resume", "run"])
def test_a_manifest_that_is_a_fifo_counts_as_none_and_never_blocks(
    tmp_path: Path, keep_earlier: bool
) -> None:
    """A FIFO named like the manifest held `campaign run --resume` (and `run --out`) for ever:
    reading it waited for a writer that never came."""
    os.mkfifo(tmp_path / MANIFEST_FILE)
    (tmp_path / "mine.txt").write_text("not ours to remove", "utf-8")
    assert opened_within(tmp_path, keep_earlier) is None
    assert (tmp_path / "mine.txt").exists()


@pytest.mark.parametrize("keep_earlier", [True, False], ids=["resume", "run"])
def test_a_manifest_nested_too_deep_counts_as_none_and_is_not_a_traceback(
    tmp_path: Path, keep_earlier: bool
) -> None:
    """JSON arrays nested 100,000 deep made json.loads raise RecursionError, a traceback."""
    depth = 100_000
    (tmp_path / MANIFEST_FILE).write_text("[" * depth + "]" * depth, "utf-8")
    assert opened_within(tmp_path, keep_earlier) is None
