"""The `quadcosim` subcommands' handlers: each a few lines over a function a Python user can call.

Heavy modules load inside the handlers, so `quadcosim --help` stays fast; the flags that reach
them are declared in quadcosim/cli_flags.py, the entry point is quadcosim/cli.py.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
from pathlib import Path
from typing import Any, TypeVar

from quadcosim.errors import FlightFailed, FlightsNotFlown
from quadcosim.registry import INPROC
from quadcosim.units import US_PER_S

T = TypeVar("T")
LOG_FORMAT = "%(asctime)s %(name)s %(levelname)s: %(message)s"


def cmd_fmu_build(args: argparse.Namespace) -> int:
    from quadcosim.fmu.build import build_fmu

    print(f"built {build_fmu(Path(args.out), fmi_version=args.fmi_version)}")
    return 0


def cmd_firmware_build(args: argparse.Namespace) -> int:
    from quadcosim.link.firmware.lockstep_clock import clock_library
    from quadcosim.link.firmware.sitl_build import DEFAULT_VERSION, VARIANT_OPTIONS, build_sitl
    from quadcosim.registry import LOCKSTEP

    for variant in args.variant or tuple(VARIANT_OPTIONS):
        built = build_sitl(args.version or DEFAULT_VERSION, variant)
        print(f"built {built.executable} ({args.firmware} {built.version}, {variant})")
        if variant == LOCKSTEP:
            print(f"built {clock_library()} (the lockstep clock)")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from quadcosim.fmu.build import ensure_fmu
    from quadcosim.fmu.demo import format_rows, open_loop_demo

    print(f"FMU: {ensure_fmu()}")
    print("Open loop: 2 s hover on m*g/4 per rotor, then 2 s climb on 1.10 x hover thrust")
    print(format_rows(open_loop_demo()))
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from quadcosim.scenarios.output.figure_drawer import FigureDrawer, start_method

    # Where they are forked, the figures' drawing processes start first: they import matplotlib
    # while this process imports the flight's modules and flies (a bad input kills them at once).
    # Spawned ones cost a whole interpreter each: run_and_write starts those once the input is
    # checked.
    if not args.plots or start_method() != "fork":
        return _run(args, None)
    with FigureDrawer(method="fork") as drawer:
        return _run(args, drawer)


def _run(args: argparse.Namespace, drawer: Any) -> int:
    from quadcosim.scenarios.experiments.run import RunRequest, run_and_write
    from quadcosim.scenarios.output.run_text import format_run

    endpoint = getattr(args, "controller_endpoint", None)
    request = from_flags(
        RunRequest,
        args,
        out_dir=Path(args.out),
        duration_s=args.duration,
        controller_endpoint=None if endpoint is None else f"{endpoint[0]}:{endpoint[1]}",
        gcs=None if args.gcs is None else f"{args.gcs[0]}:{args.gcs[1]}",
        timing=link_timing_from_flags(args),
    )
    if request.transport != INPROC:
        log_to_stderr()
    result, files = run_and_write(request, drawer=drawer)
    print(format_run(result, files))
    if not result.completed:
        raise FlightFailed(
            f"flight {result.status} {result.message} (partial results in {request.out_dir})"
        )
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from quadcosim.scenarios.experiments.compare import RUNS_DIR, format_main_table, run_compare

    out = Path(args.out)
    comparison = run_compare(
        args.scenarios.split(","),
        args.controllers.split(","),
        duration_s=args.duration,
        out_dir=out,
        plots=args.plots,
        workers=args.workers,
        plant_fmu=args.plant_fmu,
        flight_computer=args.flight_computer,
        step=args.step,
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


def cmd_controller(args: argparse.Namespace) -> int:
    from quadcosim.controller.config import ControllerConfig
    from quadcosim.link.flight_controller.config_json import (
        config_from_json,
        deployment_from_json,
    )
    from quadcosim.link.flight_controller.controller_command import (
        exit_at_once,
        run_controller_process,
    )
    from quadcosim.link.flight_controller.process_options import ControllerProcessOptions

    log_to_stderr()
    config = (
        config_from_json(args.config_json)
        if args.config_json
        else ControllerConfig(control_period_s=args.control_period_s)
    )
    options = from_flags(
        ControllerProcessOptions,
        args,
        spin_s=args.spin_us / US_PER_S,
        config=config,
        tlog_path=args.tlog,
        flight_computer=(
            deployment_from_json(args.flight_computer_json) if args.flight_computer_json else None
        ),
    )
    side_tasks = []
    if args.gcs_listen is not None:
        from quadcosim.link.ground_station.controller_station import ControllerStation
        from quadcosim.link.wire.parameters import vehicle_parameters

        side_tasks.append(ControllerStation(args.gcs_listen, vehicle_parameters(config, None)))
    code = run_controller_process(options, side_tasks)
    if options.exit_with_parent:  # a spawned controller: nothing else runs in this process
        exit_at_once(code)
    return code


def cmd_latency(args: argparse.Namespace) -> int:
    from quadcosim.link.relay.impairment import Impairment
    from quadcosim.scenarios.experiments.latency import LatencyRequest, format_latency, run_latency

    log_to_stderr()
    request = from_flags(
        LatencyRequest,
        args,
        out_dir=Path(args.out),
        duration_s=args.duration,
        impairment=from_flags(Impairment, args),
    )
    print(format_latency(run_latency(request)))
    return 0


def cmd_campaign_run(args: argparse.Namespace) -> int:
    from quadcosim.scenarios.campaign.runner import CampaignRequest, run_campaign
    from quadcosim.scenarios.campaign.text import format_outcome

    request = from_flags(CampaignRequest, args, out=Path(args.out), report=args.plots)
    outcome = run_campaign(request)
    print(format_outcome(outcome))
    if outcome.flights_not_flown:
        raise FlightsNotFlown(
            f"{outcome.flights_not_flown} flights not flown; every flight that flew is stored: "
            f"`quadcosim campaign run ... --out {outcome.folder} --resume` flies the rest"
        )
    failed = outcome.statuses.get("failed", 0)
    if failed:
        raise FlightFailed(f"{failed} flights failed (raised); their rows say why")
    return 0


def cmd_campaign_report(args: argparse.Namespace) -> int:
    from quadcosim.scenarios.campaign.runner import write_analysis

    for path in write_analysis(Path(args.folder)):
        print(f"wrote {path}")
    return 0


def cmd_timing_calibrate(args: argparse.Namespace) -> int:
    from quadcosim.scenarios.experiments.timing_calibration import run_calibration

    out = Path(args.out)
    work = Path(args.work) if args.work else out / "work"
    written = run_calibration(out, work)
    if args.daqp_sources:
        from quadcosim.scenarios.experiments.timing_daqp import run_daqp_calibration

        written += run_daqp_calibration(Path(args.daqp_sources), out, work)
    for path in dict.fromkeys(written):
        print(f"wrote {path}")
    return 0


def link_timing_from_flags(args: argparse.Namespace):
    from quadcosim.link.simulator.timing import LinkTiming

    return from_flags(LinkTiming, args)


def from_flags(cls: type[T], args: argparse.Namespace, **values: Any) -> T:
    """A `cls` dataclass from the flags named like its fields, plus `values`; a flag left at
    None takes the dataclass's default (defaults are said once, in the dataclass)."""
    given = {
        f.name: getattr(args, f.name)
        for f in dataclasses.fields(cls)
        if getattr(args, f.name, None) is not None
    }
    return cls(**{**given, **values})


def log_to_stderr() -> None:
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format=LOG_FORMAT)
