"""The `quadcosim` command line: a thin layer that parses flags and calls plain functions.

Every subcommand is registered here; each handler is a few lines over a function a Python user
can call too. Heavy modules load inside the handlers, so `quadcosim --help` stays fast. Exit
codes (README): 0 completed; 1 a bug (the traceback is kept); 2 bad input or environment (one
line); 3 the flight itself failed (partial results written); 130 interrupted.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn, TypeVar

from quadcosim import __version__
from quadcosim.errors import (
    BAD_INPUT_EXIT_CODE,
    INTERRUPTED_EXIT_CODE,
    FlightFailed,
    QuadcosimError,
)
from quadcosim.registry import (
    ALL_CONTROLLER_NAMES,
    INPROC,
    LOCKSTEP,
    PAPER_SCENARIOS,
    TRANSPORT_NAMES,
    UDP_TRANSPORT_NAMES,
)
from quadcosim.threads import limit_blas_threads
from quadcosim.units import US_PER_S

T = TypeVar("T")
LOG_FORMAT = "%(asctime)s %(name)s %(levelname)s: %(message)s"
EXTERNAL_CONTROLLER_LABEL = "external"
CAMPAIGN_MAX_SAMPLES = 1000
"""--max-samples' default (scenarios.campaign.runner.DEFAULT_MAX_SAMPLES; a test checks)."""


# ---- flag types ------------------------------------------------------------------------------
def _address(text: str) -> tuple[str, int]:
    from quadcosim.link.wire.udp import parse_address

    try:
        return parse_address(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _folder(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a folder, got an empty string")
    return text


def _delays(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(item) for item in text.split(",") if item.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers like 0,5,10, got {text!r}") from None
    if not values or any(not v >= 0.0 for v in values):
        raise argparse.ArgumentTypeError(f"delays must be >= 0 ms, got {text!r}")
    return values


def _from_flags(cls: type[T], args: argparse.Namespace, **values: Any) -> T:
    """A `cls` dataclass from the flags named like its fields, plus `values`; a flag left at
    None takes the dataclass's default (defaults are said once, in the dataclass)."""
    given = {
        f.name: getattr(args, f.name)
        for f in dataclasses.fields(cls)
        if getattr(args, f.name, None) is not None
    }
    return cls(**{**given, **values})


def _log_to_stderr() -> None:
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format=LOG_FORMAT)


# ---- handlers --------------------------------------------------------------------------------
def _cmd_fmu_build(args: argparse.Namespace) -> int:
    from quadcosim.fmu.build import build_fmu

    print(f"built {build_fmu(Path(args.out), fmi_version=args.fmi_version)}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from quadcosim.fmu.build import ensure_fmu
    from quadcosim.fmu.demo import format_rows, open_loop_demo

    print(f"FMU: {ensure_fmu()}")
    print("Open loop: 2 s hover on m*g/4 per rotor, then 2 s climb on 1.10 x hover thrust")
    print(format_rows(open_loop_demo()))
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from quadcosim.scenarios.run import RunRequest, run_and_write
    from quadcosim.scenarios.run_text import format_run

    endpoint = getattr(args, "controller_endpoint", None)
    request = _from_flags(
        RunRequest,
        args,
        out_dir=Path(args.out),
        duration_s=args.duration,
        controller_endpoint=None if endpoint is None else f"{endpoint[0]}:{endpoint[1]}",
        gcs=None if args.gcs is None else f"{args.gcs[0]}:{args.gcs[1]}",
        timing=_timing(args),
    )
    if request.transport != INPROC:
        _log_to_stderr()
    result, files = run_and_write(request)
    print(format_run(result, files))
    if not result.completed:
        raise FlightFailed(
            f"flight {result.status} {result.message} (partial results in {request.out_dir})"
        )
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from quadcosim.scenarios.compare import RUNS_DIR, format_main_table, run_compare

    out = Path(args.out)
    comparison = run_compare(
        args.scenarios.split(","),
        args.controllers.split(","),
        duration_s=args.duration,
        out_dir=out,
        plots=args.plots,
        workers=args.workers,
        plant_fmu=args.plant_fmu,
    )
    print(format_main_table(comparison))
    print(f"wrote the summary and figures to {out}, one folder per flight under {out / RUNS_DIR}")
    aborted = comparison.aborted()
    if aborted:
        first = aborted[0]
        raise FlightFailed(
            f"{len(aborted)} of {len(comparison.runs)} flights did not complete, first "
            f"{first.scenario}/{first.controller}: {first.status} {first.message}"
        )
    return 0


def _cmd_controller(args: argparse.Namespace) -> int:
    from quadcosim.controller.config import ControllerConfig
    from quadcosim.link.flight_controller.config_json import config_from_json
    from quadcosim.link.flight_controller.controller_process import run_controller_process
    from quadcosim.link.flight_controller.process_options import ControllerProcessOptions

    _log_to_stderr()
    config = (
        config_from_json(args.config_json)
        if args.config_json
        else ControllerConfig(control_period_s=args.control_period_s)
    )
    options = _from_flags(
        ControllerProcessOptions,
        args,
        spin_s=args.spin_us / US_PER_S,
        config=config,
        tlog_path=args.tlog,
    )
    return run_controller_process(options)


def _cmd_latency(args: argparse.Namespace) -> int:
    from quadcosim.link.relay.impairment import Impairment
    from quadcosim.scenarios.latency import LatencyRequest, format_latency, run_latency

    _log_to_stderr()
    request = _from_flags(
        LatencyRequest,
        args,
        out_dir=Path(args.out),
        duration_s=args.duration,
        impairment=_from_flags(Impairment, args),
    )
    print(format_latency(run_latency(request)))
    return 0


def _cmd_campaign_run(args: argparse.Namespace) -> int:
    from quadcosim.scenarios.campaign.runner import CampaignRequest, run_campaign
    from quadcosim.scenarios.campaign.text import format_outcome

    request = _from_flags(CampaignRequest, args, out=Path(args.out), report=args.plots)
    outcome = run_campaign(request)
    print(format_outcome(outcome))
    failed = outcome.statuses.get("failed", 0)
    if failed:
        raise FlightFailed(f"{failed} flights failed (raised); their rows say why")
    return 0


def _cmd_campaign_report(args: argparse.Namespace) -> int:
    from quadcosim.scenarios.campaign.runner import write_analysis

    for path in write_analysis(Path(args.folder)):
        print(f"wrote {path}")
    return 0


def _until_ci(text: str) -> tuple[str, float]:
    from quadcosim.scenarios.metrics import FLIGHT_METRICS

    metric, _, width = text.partition("=")
    if metric not in FLIGHT_METRICS:
        raise argparse.ArgumentTypeError(
            f"{metric!r} is not a flight metric ({', '.join(FLIGHT_METRICS)})"
        )
    try:
        value = float(width)
    except ValueError:
        value = float("nan")
    if not value > 0.0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected METRIC=WIDTH with a width > 0, got {text!r}")
    return metric, value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def _timing(args: argparse.Namespace):
    from quadcosim.link.simulator.timing import LinkTiming

    return _from_flags(LinkTiming, args)


# ---- parser ----------------------------------------------------------------------------------
def _add_flight_flags(parser: argparse.ArgumentParser) -> None:
    """--scenario, --duration, --seed, --out: what every flying command takes."""
    parser.add_argument("--scenario", required=True, help="a shipped scenario name or a .toml path")
    parser.add_argument(
        "--duration",
        type=float,
        metavar="SECONDS",
        help="fly this long instead of the scenario's duration_s",
    )
    parser.add_argument("--seed", type=int, metavar="N", help="seed of the random disturbances")
    _add_no_plots_flag(parser)
    parser.add_argument(
        "--out", required=True, type=_folder, metavar="DIR", help="folder for the results"
    )
    _add_plant_fmu_flag(parser)


def _add_plant_fmu_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--plant-fmu",
        type=Path,
        metavar="PATH",
        help="fly this plant FMU (FMI 2.0/3.0 CS, docs/plant-interface.md) instead of ours",
    )


def _add_no_plots_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--no-plots",
        dest="plots",
        action="store_false",
        help="write the results without the PNG figures (drawing them is most of a short run)",
    )


def _add_link_flags(parser: argparse.ArgumentParser) -> None:
    """--signing-key and the UDP transports' timing flags (defaults from LinkTiming)."""
    from quadcosim.link.simulator.timing import LinkTiming

    parser.add_argument(
        "--signing-key", type=Path, metavar="FILE", help="MAVLink 2 signing key file (32 bytes)"
    )
    t = LinkTiming()
    timing_flags = (
        ("--connect-timeout-s", float, t.connect_timeout_s, "wait this long for the controller"),
        ("--answer-timeout-s", float, t.answer_timeout_s, "lockstep: resend after this long"),
        ("--max-resends", int, t.max_resends, "lockstep: resends before the flight ends"),
        ("--link-timeout-s", float, t.link_timeout_s, "realtime: failsafe after this long"),
        ("--failsafe-abort-s", float, t.failsafe_abort_s, "realtime: end after this failsafe"),
    )
    for flag, kind, default, text in timing_flags:
        parser.add_argument(flag, type=kind, default=default, help=f"{text} (default: {default})")


def _add_gcs_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--gcs",
        type=_address,
        metavar="HOST:PORT",
        help="stream the flight to a ground station listening there, as the vehicle "
        "(e.g. 127.0.0.1:14550 for QGroundControl or mavproxy.py --master udpin:...)",
    )


def _add_run_commands(commands: argparse._SubParsersAction) -> None:
    run = commands.add_parser("run", help="fly one scenario with one controller, write its results")
    _add_flight_flags(run)
    run.add_argument("--controller", required=True, choices=ALL_CONTROLLER_NAMES)
    run.add_argument("--transport", choices=TRANSPORT_NAMES, default=INPROC)
    _add_gcs_flag(run)
    _add_link_flags(run)
    run.set_defaults(handler=_cmd_run)

    sim = commands.add_parser("sim", help="fly a scenario against a controller someone else runs")
    _add_flight_flags(sim)
    sim.add_argument("--controller-endpoint", required=True, type=_address, metavar="HOST:PORT")
    sim.add_argument(
        "--transport",
        choices=UDP_TRANSPORT_NAMES,
        default=LOCKSTEP,
        help="how the flight is paced (default: %(default)s)",
    )
    _add_gcs_flag(sim)
    sim.add_argument(
        "--controller",
        default=EXTERNAL_CONTROLLER_LABEL,
        help="label of the controller in result.json (default: %(default)s)",
    )
    _add_link_flags(sim)
    sim.set_defaults(handler=_cmd_run)

    compare = commands.add_parser("compare", help="every controller on every paper scenario")
    compare.add_argument(
        "--duration",
        type=float,
        metavar="SECONDS",
        help="shorten every flight to this (default: 20 s as in the paper)",
    )
    compare.add_argument(
        "--controllers",
        default=",".join(ALL_CONTROLLER_NAMES),
        help="comma-separated (default: %(default)s)",
    )
    compare.add_argument(
        "--scenarios",
        default=",".join(PAPER_SCENARIOS),
        help="comma-separated names or .toml paths (default: %(default)s)",
    )
    compare.add_argument(
        "--out", required=True, type=_folder, metavar="DIR", help="folder for the results"
    )
    _add_no_plots_flag(compare)
    compare.add_argument(
        "--workers",
        type=_positive_int,
        metavar="N",
        help="processes flying at once (default: one per core; 1: one after another here)",
    )
    _add_plant_fmu_flag(compare)
    compare.set_defaults(handler=_cmd_compare)


def _add_controller_command(commands: argparse._SubParsersAction) -> None:
    from quadcosim.controller.config import ControllerConfig
    from quadcosim.link.flight_controller.process_options import (
        DEFAULT_SPIN_S,
        DEFAULT_STATE_TIMEOUT_S,
    )

    ctl = commands.add_parser("controller", help="run one controller as a MAVLink/UDP process")
    ctl.add_argument("--controller", required=True, choices=ALL_CONTROLLER_NAMES)
    where = ctl.add_mutually_exclusive_group(required=True)
    where.add_argument(
        "--listen",
        type=_address,
        metavar="HOST:PORT",
        help="wait for a simulator here (port 0: any free port, printed)",
    )
    where.add_argument(
        "--connect", type=_address, metavar="HOST:PORT", help="send to a simulator listening here"
    )
    ctl.add_argument(
        "--signing-key", type=Path, metavar="FILE", help="MAVLink 2 signing key file (32 bytes)"
    )
    ctl.add_argument(
        "--lockstep", action="store_true", help="set the LOCKSTEP flag in HIL_ACTUATOR_CONTROLS"
    )
    ctl.add_argument(
        "--state-timeout-s",
        type=float,
        default=DEFAULT_STATE_TIMEOUT_S,
        help="failsafe after this long without ODOMETRY (default: %(default)s)",
    )
    ctl.add_argument(
        "--spin-us",
        type=float,
        default=DEFAULT_SPIN_S * US_PER_S,
        help="busy-poll this long before blocking (default: %(default)s)",
    )
    ctl.add_argument(
        "--control-period-s",
        type=float,
        default=ControllerConfig().control_period_s,
        help="period the MPC is discretised at (default: %(default)s)",
    )
    ctl.add_argument("--tlog", type=Path, metavar="FILE", help="record this side's packets")
    ctl.add_argument("--config-json", help=argparse.SUPPRESS)
    ctl.add_argument("--exit-with-parent", action="store_true", help=argparse.SUPPRESS)
    ctl.set_defaults(handler=_cmd_controller)


def _add_latency_command(commands: argparse._SubParsersAction) -> None:
    from quadcosim.link.relay.impairment import Impairment

    lat = commands.add_parser("latency", help="real-time flight over UDP: latency report")
    lat.add_argument("--scenario", required=True, help="a shipped scenario name or a .toml path")
    lat.add_argument("--controller", required=True, choices=ALL_CONTROLLER_NAMES)
    lat.add_argument(
        "--out", required=True, type=_folder, metavar="DIR", help="folder for the results"
    )
    lat.add_argument("--rate-hz", type=float, help="control rate (default: the scenario's)")
    lat.add_argument("--duration", type=float, metavar="SECONDS")
    none = Impairment()
    impairments = (
        ("--delay-ms", none.delay_ms, "injected one-way delay [ms]"),
        ("--jitter-ms", none.jitter_ms, "uniform spread around the delay [ms]"),
        ("--loss", none.loss, "drop probability per datagram"),
        ("--duplicate", none.duplicate, "probability of sending a datagram twice"),
        ("--reorder", none.reorder, "probability of holding a datagram back"),
    )
    for flag, default, text in impairments:
        lat.add_argument(flag, type=float, default=default, help=f"{text} (default: {default})")
    lat.add_argument(
        "--seed", type=int, metavar="N", help="seed of the impairments and of the disturbances"
    )
    lat.add_argument(
        "--sweep-delay-ms",
        type=_delays,
        metavar="D1,D2,...",
        help="also fly once per delay and plot tracking RMSE against it",
    )
    lat.add_argument("--signing-key", type=Path, metavar="FILE")
    lat.set_defaults(handler=_cmd_latency)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line, like every other error."""

    def error(self, message: str) -> NoReturn:
        command = self.prog.removeprefix("quadcosim").strip()
        where = f"{command}: " if command else ""
        self.exit(
            BAD_INPUT_EXIT_CODE,
            f"quadcosim: error: {where}{message} (see {self.prog} --help)\n",
        )


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="quadcosim", description=__doc__.splitlines()[0])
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
    build.add_argument(
        "--fmi-version",
        type=int,
        choices=(2, 3),
        default=2,
        help="FMI 2.0 or FMI 3.0 Co-Simulation, from the same model.c (default: %(default)s)",
    )
    build.set_defaults(handler=_cmd_fmu_build)

    demo = commands.add_parser("demo", help="build the FMU and fly an open-loop hover and climb")
    demo.set_defaults(handler=_cmd_demo)

    _add_run_commands(commands)
    _add_controller_command(commands)
    _add_latency_command(commands)
    _add_campaign_commands(commands)
    return parser


def _add_campaign_commands(commands: argparse._SubParsersAction) -> None:
    campaign = commands.add_parser("campaign", help="Monte Carlo and sweeps over many flights")
    sub = campaign.add_subparsers(dest="campaign_command", required=True, metavar="SUBCOMMAND")
    run = sub.add_parser("run", help="fly a campaign file's flights, then write stats and report")
    run.add_argument("campaign", help="a campaign .toml file or a shipped campaign's name")
    run.add_argument("--out", required=True, type=_folder, help="the campaign's folder")
    run.add_argument(
        "--workers", type=_positive_int, help="local worker processes (default: one per core)"
    )
    run.add_argument("--scheduler", help="tcp://HOST:PORT of a Dask scheduler to fly on")
    run.add_argument(
        "--resume", action="store_true", help="fly only the flights the folder does not hold"
    )
    run.add_argument(
        "--until-ci",
        type=_until_ci,
        metavar="METRIC=WIDTH",
        help="fly more samples until every median's 95%% CI of METRIC is narrower than WIDTH",
    )
    run.add_argument(
        "--max-samples",
        type=_positive_int,
        default=CAMPAIGN_MAX_SAMPLES,
        help="the sample cap of --until-ci (default: %(default)s)",
    )
    run.add_argument(
        "--no-report",
        dest="plots",
        action="store_false",
        help="skip stats.json and the report (`campaign report` writes them later)",
    )
    _add_plant_fmu_flag(run)
    run.set_defaults(handler=_cmd_campaign_run)
    report = sub.add_parser("report", help="write stats.json and the report from a folder's rows")
    report.add_argument("folder", help="a campaign's folder")
    report.set_defaults(handler=_cmd_campaign_report)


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
