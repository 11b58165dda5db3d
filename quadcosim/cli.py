"""The `quadcosim` command line: a thin layer that parses flags and calls plain functions."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from quadcosim import __version__

ERROR_EXIT_CODE = 2


def _cmd_fmu_build(args: argparse.Namespace) -> int:
    from quadcosim.fmu.build import build_fmu

    path = build_fmu(Path(args.out))
    print(f"built {path}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from quadcosim.fmu.build import ensure_fmu
    from quadcosim.fmu.demo import format_rows, open_loop_demo

    print(f"FMU: {ensure_fmu()}")
    print("Open loop: 2 s hover on m*g/4 per rotor, then 2 s climb on 1.10 x hover thrust")
    print(format_rows(open_loop_demo()))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="quadcosim", description=__doc__)
    parser.add_argument("--version", action="version", version=f"quadcosim {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    fmu = commands.add_parser("fmu", help="the plant FMU")
    fmu_commands = fmu.add_subparsers(dest="fmu_command", required=True, metavar="SUBCOMMAND")
    build = fmu_commands.add_parser("build", help="compile the Quadrotor FMU with the system C compiler")
    build.add_argument("--out", default="Quadrotor.fmu", help="output .fmu path (default: %(default)s)")
    build.set_defaults(handler=_cmd_fmu_build)

    demo = commands.add_parser("demo", help="build the FMU and fly an open-loop hover and climb")
    demo.set_defaults(handler=_cmd_demo)

    from quadcosim.link.commands import add_commands as add_link_commands

    add_link_commands(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; errors become one line on stderr and a non-zero exit code."""
    args = build_parser().parse_args(argv)
    handler: Callable[[argparse.Namespace], int] = args.handler
    try:
        return handler(args)
    except KeyboardInterrupt:
        print("quadcosim: interrupted", file=sys.stderr)
        return 130
    except (ValueError, KeyError, OSError, RuntimeError) as error:
        message = str(error).strip().splitlines()
        print(f"quadcosim: error: {message[0] if message else type(error).__name__}", file=sys.stderr)
        for line in message[1:]:
            print(f"  {line}", file=sys.stderr)
        return ERROR_EXIT_CODE


if __name__ == "__main__":
    sys.exit(main())
