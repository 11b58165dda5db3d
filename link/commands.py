"""The link's command-line subcommands (controller, sim, latency), registered on the main parser."""

from __future__ import annotations

import argparse


def add_commands(commands: argparse._SubParsersAction) -> None:
    """Register the link subcommands; each sets `handler` to a function(args) -> exit code."""
