"""The `quadcosim` command line: a thin layer that parses flags and calls plain functions.

This is the entry point: the parser of every subcommand (their flags in quadcosim/cli_flags.py,
their handlers, each a few lines over a function a Python user can call too, in
quadcosim/cli_handlers.py), the exit codes and the signals. Heavy modules load inside the
handlers, so `quadcosim --help` stays fast. Exit codes (README): 0 completed; 1 a bug (the
traceback is kept); 2 bad input or environment (one line); 3 the flight itself failed (partial
results written); 4 a campaign left flights not flown; 130 interrupted.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from typing import NoReturn

from quadcosim.cli_flags import (
    add_campaign_commands,
    add_controller_command,
    add_firmware_commands,
    add_latency_command,
    add_run_commands,
    add_timing_commands,
)
from quadcosim.cli_handlers import cmd_demo, cmd_fmu_build
from quadcosim.errors import BAD_INPUT_EXIT_CODE, INTERRUPTED_EXIT_CODE, QuadcosimError
from quadcosim.threads import limit_blas_threads


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line, like every other error."""

    def error(self, message: str) -> NoReturn:
        command = self.prog.removeprefix("quadcosim").strip()
        where = f"{command}: " if command else ""
        self.exit(
            BAD_INPUT_EXIT_CODE,
            f"quadcosim: error: {where}{message} (see {self.prog} --help)\n",
        )


class _Version(argparse.Action):
    """--version: quadcosim's version, looked up only when asked (importlib.metadata takes about
    40 ms, which every command would otherwise pay before it starts its work: `run` starts its
    figures' drawing processes first)."""

    def __init__(self, option_strings: Sequence[str], dest: str, **_: object) -> None:
        super().__init__(
            option_strings, dest, nargs=0, default=argparse.SUPPRESS, help="show the version"
        )

    def __call__(self, parser: argparse.ArgumentParser, *_: object) -> NoReturn:
        import quadcosim

        print(f"quadcosim {quadcosim.__version__}")  # on stdout, as argparse's own action
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="quadcosim", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action=_Version)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    fmu = commands.add_parser("fmu", help="the plant FMU")
    fmu_commands = fmu.add_subparsers(dest="fmu_command", required=True, metavar="SUBCOMMAND")
    build = fmu_commands.add_parser(
        "build", help="compile the Quadrotor FMU with the system C compiler"
    )
    build.add_argument(
        "--out", default="Quadrotor.fmu", help="output .fmu path (default: %(default)s)"
    )
    build.add_argument(
        "--fmi-version",
        type=int,
        choices=(2, 3),
        default=2,
        help="FMI 2.0 or FMI 3.0 Co-Simulation, from the same model.c (default: %(default)s)",
    )
    build.set_defaults(handler=cmd_fmu_build)

    add_firmware_commands(commands)

    demo = commands.add_parser("demo", help="build the FMU and fly an open-loop hover and climb")
    demo.set_defaults(handler=cmd_demo)

    add_run_commands(commands)
    add_controller_command(commands)
    add_latency_command(commands)
    add_campaign_commands(commands)
    add_timing_commands(commands)
    return parser


def _print_error(error: BaseException) -> None:
    message = str(error).strip().splitlines()
    first = message[0] if message else type(error).__name__
    print(f"quadcosim: error: {first}", file=sys.stderr)
    for line in message[1:]:
        print(f"  {line}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point. quadcosim's own errors and the environment's (OSError) become one line on
    stderr and their exit code; any other exception is a bug and propagates with its traceback
    (Python exits 1)."""
    limit_blas_threads()
    args = build_parser().parse_args(argv)
    handler: Callable[[argparse.Namespace], int] = args.handler
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if in_main_thread else None
    try:
        return handler(args)
    except KeyboardInterrupt as stopped:
        detail = f": {stopped}" if str(stopped) else ""
        print(f"quadcosim: interrupted{detail}", file=sys.stderr)
        return INTERRUPTED_EXIT_CODE
    except QuadcosimError as error:
        _print_error(error)
        return error.exit_code
    except OSError as error:
        _print_error(error)
        return BAD_INPUT_EXIT_CODE
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)


def _terminate(signum: int, _frame: object) -> None:
    """SIGTERM stops a command like Ctrl-C does: what was flown is written, exit code 130."""
    raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")


if __name__ == "__main__":
    sys.exit(main())
