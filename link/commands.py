"""The link's command-line subcommands (controller, sim, latency), registered on the main parser.

Each handler is thin: it turns flags into options and calls a plain function. Imports are
lazy, so `quadcosim --help` stays fast and a spawned controller loads only what it needs.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

LOG_FORMAT = "%(asctime)s %(name)s %(levelname)s: %(message)s"
US_PER_S = 1e6


def _address(text: str):
    from quadcosim.link.udp import parse_address

    try:
        return parse_address(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _delays(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(item) for item in text.split(",") if item.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers like 0,5,10, got {text!r}") from None
    if not values or any(not v >= 0.0 for v in values):
        raise argparse.ArgumentTypeError(f"delays must be >= 0 ms, got {text!r}")
    return values


def _log_to_stderr() -> None:
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format=LOG_FORMAT)


def _cmd_controller(args: argparse.Namespace) -> int:
    from quadcosim.controller.config import ControllerConfig
    from quadcosim.link.config_json import config_from_json
    from quadcosim.link.controller_process import ControllerProcessOptions, run_controller_process

    _log_to_stderr()
    config = (
        config_from_json(args.config_json)
        if args.config_json
        else ControllerConfig(control_period_s=args.control_period_s)
    )
    options = ControllerProcessOptions(
        controller=args.controller,
        listen=args.listen,
        connect=args.connect,
        signing_key=args.signing_key,
        lockstep=args.lockstep,
        state_timeout_s=args.state_timeout_s,
        spin_s=args.spin_us / US_PER_S,
        config=config,
        tlog_path=args.tlog,
        exit_with_parent=args.exit_with_parent,
    )
    return run_controller_process(options)


def _timing(args: argparse.Namespace):
    from quadcosim.link.timing import LinkTiming

    return LinkTiming(
        connect_timeout_s=args.connect_timeout_s,
        answer_timeout_s=args.answer_timeout_s,
        max_resends=args.max_resends,
        link_timeout_s=args.link_timeout_s,
        failsafe_abort_s=args.failsafe_abort_s,
    )


def _cmd_sim(args: argparse.Namespace) -> int:
    from quadcosim.link.options import TransportOptions
    from quadcosim.link.udp import format_address
    from quadcosim.scenarios.run import (
        TLOG_FILE,
        format_run,
        prepare_scenario,
        run_flight,
        write_run,
    )

    _log_to_stderr()
    scenario = prepare_scenario(args.scenario, duration_s=args.duration, seed=args.seed)
    out = Path(args.out)
    options = TransportOptions(
        signing_key=args.signing_key,
        tlog_path=out / TLOG_FILE,
        report_path=out / "link.json",
        controller_endpoint=format_address(args.controller_endpoint),
        timing=_timing(args),
    )
    result = run_flight(scenario, args.controller, transport=args.transport, options=options)
    print(format_run(result, write_run(result, out)))
    if not result.completed:
        raise RuntimeError(f"flight {result.status} (partial results in {out})")
    return 0


def _cmd_latency(args: argparse.Namespace) -> int:
    from quadcosim.link.latency import LatencyRequest, format_latency, run_latency
    from quadcosim.link.relay import Impairment

    _log_to_stderr()
    impairment = Impairment(
        delay_ms=args.delay_ms,
        jitter_ms=args.jitter_ms,
        loss=args.loss,
        duplicate=args.duplicate,
        reorder=args.reorder,
    )
    request = LatencyRequest(
        scenario=args.scenario,
        controller=args.controller,
        out_dir=Path(args.out),
        rate_hz=args.rate_hz,
        duration_s=args.duration,
        impairment=impairment,
        seed=args.seed,
        sweep_delay_ms=args.sweep_delay_ms,
        signing_key=args.signing_key,
    )
    report = run_latency(request)
    print(format_latency(report))
    return 0


def _add_timing_flags(parser: argparse.ArgumentParser) -> None:
    from quadcosim.link.timing import LinkTiming

    t = LinkTiming()
    parser.add_argument(
        "--connect-timeout-s",
        type=float,
        default=t.connect_timeout_s,
        help="wait this long for the controller's HEARTBEAT (default: %(default)s)",
    )
    parser.add_argument(
        "--answer-timeout-s",
        type=float,
        default=t.answer_timeout_s,
        help="lockstep: resend after this long without an answer (default: %(default)s)",
    )
    parser.add_argument(
        "--max-resends",
        type=int,
        default=t.max_resends,
        help="lockstep: resends before the flight ends (default: %(default)s)",
    )
    parser.add_argument(
        "--link-timeout-s",
        type=float,
        default=t.link_timeout_s,
        help="realtime: failsafe after this long without an answer (default: %(default)s)",
    )
    parser.add_argument(
        "--failsafe-abort-s",
        type=float,
        default=t.failsafe_abort_s,
        help="realtime: end the flight after this long in failsafe (default: %(default)s)",
    )


def add_commands(commands: argparse._SubParsersAction) -> None:
    """Register the link subcommands; each sets `handler` to a function(args) -> exit code."""
    names = "pid, mpc, cascade, parallel"
    ctl = commands.add_parser("controller", help="run one controller as a MAVLink/UDP process")
    ctl.add_argument("--controller", required=True, help=f"one of {names}")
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
        default=0.5,
        help="failsafe after this long without ODOMETRY (default: %(default)s)",
    )
    ctl.add_argument(
        "--spin-us",
        type=float,
        default=2000.0,
        help="busy-poll this long before blocking (default: %(default)s)",
    )
    ctl.add_argument(
        "--control-period-s",
        type=float,
        default=0.01,
        help="period the MPC is discretised at (default: %(default)s)",
    )
    ctl.add_argument("--tlog", type=Path, metavar="FILE", help="record this side's packets")
    ctl.add_argument("--config-json", help=argparse.SUPPRESS)
    ctl.add_argument("--exit-with-parent", action="store_true", help=argparse.SUPPRESS)
    ctl.set_defaults(handler=_cmd_controller)

    sim = commands.add_parser("sim", help="fly a scenario against someone else's controller")
    sim.add_argument("--scenario", required=True, help="a shipped scenario name or a .toml path")
    sim.add_argument("--controller-endpoint", required=True, type=_address, metavar="HOST:PORT")
    sim.add_argument("--out", required=True, metavar="DIR", help="folder for the results")
    sim.add_argument("--transport", choices=("lockstep", "realtime"), default="lockstep")
    sim.add_argument(
        "--controller",
        default="external",
        help="label of the controller in result.json (default: %(default)s)",
    )
    sim.add_argument("--duration", type=float, metavar="SECONDS")
    sim.add_argument("--seed", type=int, metavar="N")
    sim.add_argument("--signing-key", type=Path, metavar="FILE")
    _add_timing_flags(sim)
    sim.set_defaults(handler=_cmd_sim)

    lat = commands.add_parser("latency", help="real-time flight over UDP: latency report")
    lat.add_argument("--scenario", required=True)
    lat.add_argument("--controller", required=True, help=f"one of {names}")
    lat.add_argument("--out", required=True, metavar="DIR")
    lat.add_argument("--rate-hz", type=float, help="control rate (default: the scenario's)")
    lat.add_argument("--duration", type=float, metavar="SECONDS")
    lat.add_argument("--delay-ms", type=float, default=0.0, help="injected one-way delay")
    lat.add_argument("--jitter-ms", type=float, default=0.0)
    lat.add_argument("--loss", type=float, default=0.0, help="drop probability per datagram")
    lat.add_argument("--duplicate", type=float, default=0.0)
    lat.add_argument("--reorder", type=float, default=0.0)
    lat.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the impairments and of the scenario's disturbances",
    )
    lat.add_argument(
        "--sweep-delay-ms",
        type=_delays,
        metavar="D1,D2,...",
        help="also fly once per delay and plot tracking RMSE against it",
    )
    lat.add_argument("--signing-key", type=Path, metavar="FILE")
    lat.set_defaults(handler=_cmd_latency)
