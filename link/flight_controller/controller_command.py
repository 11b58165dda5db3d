"""The `quadcosim controller` command: a ControllerProcess served until SIGTERM/SIGINT or until
its parent is gone, the ready line on stdout first and the summary on stderr last."""

from __future__ import annotations

import json
import logging
import os
import signal
import sys
from collections.abc import Sequence
from typing import NoReturn

from quadcosim.link.flight_controller.controller_process import ControllerProcess
from quadcosim.link.flight_controller.process_options import (
    READY_PREFIX,
    SUMMARY_PREFIX,
    ControllerProcessOptions,
    SideTask,
)
from quadcosim.link.wire.udp import format_address


def run_controller_process(
    options: ControllerProcessOptions, side_tasks: Sequence[SideTask] = ()
) -> int:
    """Serve until SIGTERM/SIGINT (or the parent is gone); the exit code."""
    process = ControllerProcess(options, side_tasks)
    parent_pid = os.getppid()

    def parent_gone() -> bool:
        return options.exit_with_parent and os.getppid() != parent_pid

    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: process.stop())
    process.start()
    try:
        print(f"{READY_PREFIX}{format_address(process.address)}", flush=True)
        process.serve_forever(parent_gone)
    finally:
        process.close()
        print(SUMMARY_PREFIX + json.dumps(process.summary()), file=sys.stderr, flush=True)
    return 0


def exit_at_once(code: int) -> NoReturn:
    """End this process now with exit code `code`: its output flushed and its logging shut down,
    without the interpreter freeing every module and object one by one (a fifth of a spawned
    controller process's CPU: numpy's, pymavlink's and OSQP's). Only for a process that exists
    for the command and has closed what it opened (run_controller_process closes the socket,
    the side tasks and the tlog): a spawned controller (`--exit-with-parent`)."""
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
