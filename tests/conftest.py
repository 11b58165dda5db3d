"""Fixtures every test folder shares."""

from __future__ import annotations

import signal

import pytest


def _restore_default_sigint() -> None:
    """In the child, before exec: SIGINT back to its default disposition. A suite started with
    SIGINT ignored (`nohup`, a background job, some CI runners) would otherwise hand SIG_IGN on
    to the child, whose Python then installs no KeyboardInterrupt handler and never sees the
    interrupt the test sends."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def interruptible() -> dict:
    """Keyword arguments for subprocess.run/Popen of a child that a test interrupts with
    SIGINT: the child starts with SIGINT's default disposition, whatever the suite's own."""
    return {"preexec_fn": _restore_default_sigint}
