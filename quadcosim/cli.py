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


def _cmd_run(args: argparse.Namespace) -> int:
    from quadcosim.scenarios.progress import ProgressBar
    from quadcosim.scenarios.run import (
        format_run,
        prepare_scenario,
        run_flight,
        transport_options,
        write_run,
    )

    scenario = prepare_scenario(args.scenario, duration_s=args.duration, seed=args.seed)
    out = Path(args.out)
    options = transport_options(args.transport, out, args.signing_key)
    bar = ProgressBar(1)
    try:
        result = run_flight(
            scenario,
            args.controller,
            transport=args.transport,
            options=options,
            progress=bar.flight(f"{scenario.name}/{args.controller}"),
        )
    finally:
        bar.close()
    print(format_run(result, write_run(result, out)))
    if not result.completed:
        raise RuntimeError(f"flight {result.status} (partial results in {out})")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from quadcosim.scenarios.compare import format_main_table, run_compare, write_compare

    comparison = run_compare(
        args.scenarios.split(","), args.controllers.split(","), duration_s=args.duration
    )
    written = write_compare(comparison, Path(args.out))
    print(format_main_table(comparison))
    print(
        f"wrote {', '.join(str(p) for p in written)} and one folder per flight under "
        f"{Path(args.out) / 'runs'}"
    )
    aborted = comparison.aborted()
    if aborted:
        raise RuntimeError(
            f"{len(aborted)} of {len(comparison.runs)} flights aborted, first "
            f"{aborted[0].scenario}/{aborted[0].controller}: {aborted[0].status}"
        )
    return 0


def _add_run_commands(commands: argparse._SubParsersAction) -> None:
    from quadcosim.controller.factory import CONTROLLER_NAMES
    from quadcosim.scenarios.config import PAPER_SCENARIOS

    run = commands.add_parser("run", help="fly one scenario with one controller, write its results")
    run.add_argument("--scenario", required=True, help="a shipped scenario name or a .toml path")
    run.add_argument("--controller", required=True, help=f"one of {', '.join(CONTROLLER_NAMES)}")
    run.add_argument(
        "--transport", default="inproc", help="inproc | lockstep | realtime (default: %(default)s)"
    )
    run.add_argument(
        "--duration",
        type=float,
        metavar="SECONDS",
        help="fly this long instead of the scenario's duration_s",
    )
    run.add_argument("--seed", type=int, metavar="N", help="seed of the random disturbances")
    run.add_argument(
        "--signing-key",
        type=Path,
        metavar="FILE",
        help="MAVLink 2 signing key file (UDP transports)",
    )
    run.add_argument("--out", required=True, metavar="DIR", help="folder for the results")
    run.set_defaults(handler=_cmd_run)

    compare = commands.add_parser("compare", help="every controller on every paper scenario")
    compare.add_argument(
        "--duration",
        type=float,
        metavar="SECONDS",
        help="shorten every flight to this (default: 20 s as in the paper)",
    )
    compare.add_argument(
        "--controllers",
        default=",".join(CONTROLLER_NAMES),
        help="comma-separated (default: %(default)s)",
    )
    compare.add_argument(
        "--scenarios",
        default=",".join(PAPER_SCENARIOS),
        help="comma-separated names or .toml paths (default: %(default)s)",
    )
    compare.add_argument("--out", required=True, metavar="DIR", help="folder for the results")
    compare.set_defaults(handler=_cmd_compare)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="quadcosim", description=__doc__)
    parser.add_argument("--version", action="version", version=f"quadcosim {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    fmu = commands.add_parser("fmu", help="the plant FMU")
    fmu_commands = fmu.add_subparsers(dest="fmu_command", required=True, metavar="SUBCOMMAND")
    build = fmu_commands.add_parser(
        "build", help="compile the Quadrotor FMU with the system C compiler"
    )
    build.add_argument(
        "--out", default="Quadrotor.fmu", help="output .fmu path (default: %(default)s)"
    )
    build.set_defaults(handler=_cmd_fmu_build)

    demo = commands.add_parser("demo", help="build the FMU and fly an open-loop hover and climb")
    demo.set_defaults(handler=_cmd_demo)

    _add_run_commands(commands)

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
        first = message[0] if message else type(error).__name__
        print(f"quadcosim: error: {first}", file=sys.stderr)
        for line in message[1:]:
            print(f"  {line}", file=sys.stderr)
        return ERROR_EXIT_CODE


if __name__ == "__main__":
    sys.exit(main())
