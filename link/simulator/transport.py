"""The simulator side of a MAVLink/UDP flight: one transport, paced lockstep or real time.

start() opens the simulator's socket (and the tlog), puts the relay process in between when an
impairment is asked for, spawns `quadcosim controller --connect <our socket>` unless an external
controller endpoint is given, brings the controller into the flight (handshake.py: its
HEARTBEAT, then the flight session of docs/mavlink.md §5), and starts the pacing (lockstep.py,
realtime.py) with a StepChannel; exchange() hands each step to the pacing. close() ends the
session, stops the child, the relay and the socket, and writes the link report when a report
path is set. Every error quotes the dominant reason packets were rejected, with the first
offending values (wire/rejections.py).
"""

from __future__ import annotations

import contextlib
import json
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mav

from quadcosim.c_library import CLibraryUnavailable
from quadcosim.contract import ActuatorOutput, FlightObserver, ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.controller_library import built_library
from quadcosim.controller.fuzzy_table import FuzzyTable, needed_by
from quadcosim.errors import InputError
from quadcosim.link.relay.relay_process import RelayProcess
from quadcosim.link.simulator.answers import AnswerBook
from quadcosim.link.simulator.gain_forward import GainAnswer, GainForward
from quadcosim.link.simulator.handshake import ControllerHandshake, end_session
from quadcosim.link.simulator.link_stats import LinkStats, json_ready
from quadcosim.link.simulator.lockstep import LockstepPacing
from quadcosim.link.simulator.pacing import Pacing
from quadcosim.link.simulator.realtime import RealtimePacing
from quadcosim.link.simulator.sim_link import SimulatorLink
from quadcosim.link.simulator.spawn import ControllerChild, controller_arguments, controller_command
from quadcosim.link.simulator.step_channel import StepChannel
from quadcosim.link.simulator.transport_options import CONTROLLER_LOG_FILE, TransportOptions
from quadcosim.link.wire.rejections import Rejections
from quadcosim.link.wire.signing import SigningConfig
from quadcosim.link.wire.tlog import TlogWriter
from quadcosim.link.wire.udp import Address, parse_address
from quadcosim.registry import COMPILED_STEP, LOCKSTEP, REALTIME
from quadcosim.timing.deployment import Deployment
from quadcosim.units import NS_PER_S, US_PER_S

STRAGGLER_FACTOR = 2.0
STRAGGLER_MARGIN_S = 0.05
STRAGGLER_MAX_S = 0.5
"""At close, wait up to STRAGGLER_FACTOR x the largest latency seen + the margin (at most the
max) after the last ODOMETRY for answers still in flight."""
PACINGS = {LOCKSTEP: LockstepPacing, REALTIME: RealtimePacing}


class UdpSimulatorTransport:
    """The simulator side of a MAVLink/UDP flight; `pacing` runs each step (a Transport)."""

    def __init__(
        self,
        pacing: Pacing,
        controller_name: str,
        config: ControllerConfig,
        options: TransportOptions,
        computer: Deployment | None = None,
    ) -> None:
        self.pacing = pacing
        self.computer = computer
        """The flight computer the spawned controller runs on (None: ideal)."""
        self.controller_name = controller_name
        self.config = config
        self.options = options
        self.timing = options.timing
        lead = self.timing.lead_rows or config.preview_steps
        if lead < config.preview_steps:
            raise ValueError(
                f"LinkTiming.lead_rows must be >= the controller's preview_steps "
                f"= {config.preview_steps}, got {lead}"
            )
        self.lead_rows = lead
        self.preview_steps = lead + 1
        self.endpoint_address: Address | None = (
            parse_address(options.controller_endpoint) if options.controller_endpoint else None
        )
        self.stats = LinkStats()
        self.rejections = Rejections()
        self.answers = AnswerBook(self.stats, self.rejections)
        self.period_us = round(config.control_period_s * US_PER_S)
        self.link: SimulatorLink | None = None
        self.child: ControllerChild | None = None
        self.relay: RelayProcess | None = None
        self._tlog: TlogWriter | None = None
        self._channel: StepChannel | None = None
        self._gains: GainForward | None = None
        self.controller_log_path: Path | None = (
            Path(options.tlog_path).parent / CONTROLLER_LOG_FILE
            if options.tlog_path is not None
            else None
        )

    @property
    def channel(self) -> StepChannel | None:
        """The flight's per-step channel (None before start())."""
        return self._channel

    @property
    def name(self) -> str:
        """The pacing's name: lockstep | realtime."""
        return self.pacing.name

    # -- lifecycle ---------------------------------------------------------------------------
    def start(self) -> None:
        """Open the socket, relay and tlog, spawn the controller, wait for its HEARTBEAT."""
        if self.link is not None:
            raise RuntimeError(f"{self.name} transport is already started")
        options = self.options
        signing = SigningConfig.from_key_file(options.signing_key) if options.signing_key else None
        try:
            if options.tlog_path is not None:
                self._tlog = TlogWriter(options.tlog_path)
                self._tlog.open()
            remote = self.endpoint_address
            if remote is not None and options.impairment is not None:
                remote = self._start_relay(remote)
            self.link = SimulatorLink(
                remote,
                self.stats,
                self.answers.on_answer,
                signing=signing,
                recorder=self._tlog,
                heartbeat_period_s=self.timing.heartbeat_period_s,
                timesync_period_s=self.timing.timesync_period_s,
                rejections=self.rejections,
            )
            self.link.open()
            self._channel = StepChannel(
                self.name,
                self.link,
                self.answers,
                self.stats,
                self.timing,
                lead_rows=self.lead_rows,
                vehicle=self.config.vehicle,
                exit_detail=self._child_exit_detail,
                lockstep=self.pacing.lockstep_flag,
                on_new_peer=self._new_session,
            )
            if self.endpoint_address is None:
                target = self.link.address
                if options.impairment is not None:
                    target = self._start_relay(target)
                self._spawn(target)
            ControllerHandshake(
                self.link,
                self.timing,
                self.rejections,
                child=self.child,
                endpoint_address=self.endpoint_address,
                signed=signing is not None,
                log_path=self.controller_log_path,
            ).connect(self.name, self.period_us)
            self.link.take_peer_changed()  # this controller has its session: nothing to resend
            self.pacing.start(self._channel)
        except BaseException:
            self.close()
            raise

    def exchange(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> ActuatorOutput:
        """The pacing's exchange of step `step` (the state at t_s [s]): the command to apply."""
        if self._channel is None:
            raise RuntimeError(f"{self.name} transport is not started; call start() first")
        return self.pacing.exchange(step, t_s, state, preview)

    def set_gain(self, name: str, old: float, new: float, on_value: GainAnswer) -> bool:
        """Forward a ground station's PARAM_SET of a gain to the controller (real time only;
        gain_forward.py); False: not now (lockstep, or no controller yet)."""
        if self.name != REALTIME or self.link is None or self.link.peer is None:
            return False
        if self._gains is None:
            self._gains = GainForward(self.link)
        self._gains.request(name, old, new, on_value)
        return True

    def add_observer(self, observer: FlightObserver) -> None:
        """observer.event() hears every link event (failsafe, disarmed, peer, ...) at once."""
        self.stats.listeners.append(observer.event)

    def files(self) -> list[Path]:
        """The files this transport wrote (the tlog, the link report, the controller's log)."""
        candidates = (self.options.tlog_path, self.options.report_path, self.controller_log_path)
        return [Path(p) for p in candidates if p is not None and Path(p).exists()]

    def close(self) -> None:
        """End the session; stop the controller child, relay, socket and tlog; write the
        report. Safe twice."""
        self._collect_stragglers()
        end_session(self.link, self.timing)
        if self.child is not None:
            self.child.stop()
        if self.relay is not None:
            self.relay.close()
        if self.link is not None:
            self.link.close()
        if self._tlog is not None:
            self._tlog.close()
        if self.options.report_path is not None and self.link is not None:
            path = Path(self.options.report_path)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(json_ready(self.report()), indent=1, allow_nan=False))

    def _collect_stragglers(self) -> None:
        """Wait briefly for answers still in flight, so `lost` counts only what never came."""
        link, answers = self.link, self.answers
        if link is None or not link.is_open or not answers.awaiting:
            return
        latency_s = max(self.stats.latency_ns, default=0) / NS_PER_S
        until_s = answers.newest_sent_ns / NS_PER_S + min(
            STRAGGLER_FACTOR * latency_s + STRAGGLER_MARGIN_S, STRAGGLER_MAX_S
        )
        remaining_s = until_s - time.monotonic()
        if remaining_s > 0.0:
            link.pump(remaining_s, 0.0, lambda: not answers.awaiting)

    def _start_relay(self, target: Address) -> Address:
        self.relay = RelayProcess(target, self.options.impairment, self.options.impairment_seed)
        return self.relay.start()

    def _spawn(self, target: Address) -> None:
        # Caches first, here: a child that had to build the fuzzy table itself would announce
        # itself late (and two children could build it at once).
        if needed_by(self.controller_name, self.config.fuzzy_adaptive):
            FuzzyTable.load_or_build()
        options = self.options
        if options.controller_step == COMPILED_STEP:  # and its compiled controllers
            with contextlib.suppress(CLibraryUnavailable):  # the child says why, and flies Python
                built_library()
        arguments = controller_arguments(
            self.controller_name,
            target,
            self.config,
            state_timeout_s=self.timing.controller_state_timeout_s,
            spin_s=self.controller_spin_s(),
            lockstep=self.pacing.lockstep_flag,
            signing_key=options.signing_key,
            flight_computer=self.computer,
            step=options.controller_step,
        )
        self.child = ControllerChild(controller_command(arguments), self.controller_log_path)
        self.child.start()

    def controller_spin_s(self) -> float:
        """The spawned controller's busy-poll window [s] (LinkTiming.controller_spin_s)."""
        if self.timing.controller_spin_s is not None:
            return self.timing.controller_spin_s
        return self.pacing.controller_spin_s(self.config.control_period_s)

    def _new_session(self, time_us: int) -> None:
        """A new controller answers mid-flight: it gets a session of its own from here on."""
        if self.link is not None:
            self.link.start_session(self.name, self.period_us, time_us)

    def _child_exit_detail(self) -> str:
        return "" if self.child is None else self.child.exit_detail()

    # -- report ------------------------------------------------------------------------------
    @property
    def lost_steps(self) -> int:
        """ODOMETRY messages that never got their answer."""
        return self.answers.lost

    def report(self) -> dict:
        """The link report: stats, packet counts of every layer, relay and child summary."""
        out = {"transport": self.name, "controller": self.controller_name}
        out.update(self.stats.report())
        out["session"] = self._session_report()
        if self.link is not None:
            out.update(self.link.counters_report(self.lost_steps))
        if self.relay is not None and self.relay.counters is not None:
            out["relay"] = self.relay.counters
        if self.child is not None:
            summary = self.child.summary()
            if summary is not None and summary.get("timing"):  # on a flight computer: the
                timing = summary["timing"]  # task statistics; the figures draw the timeline
                summary["timing"] = {key: v for key, v in timing.items() if key != "timeline"}
            out["controller_process"] = {
                "pid": self.child.pid,
                "returncode": self.child.returncode(),
                "summary": summary,
            }
        return out

    def _session_report(self) -> dict | None:
        start = self.link.session if self.link is not None else None
        if start is None:
            return None
        result = self.link.session_result
        return {
            "id": start.session_id,
            "mode": start.mode,
            "control_period_us": start.control_period_us,
            "signing_link_id": start.link_id,
            "result": None if result is None else mav.enums["MAV_RESULT"][result].name,
            "ended": self.link.session_ended,
        }


def udp_transport(
    kind: str,
    controller_name: str,
    config: ControllerConfig,
    options: TransportOptions,
    computer: Deployment | None = None,
) -> UdpSimulatorTransport:
    """The simulator side of a `kind` (lockstep | realtime) flight over UDP; `computer`: the
    flight computer our spawned controller runs on (None: ideal)."""
    pacing = PACINGS.get(kind)
    if pacing is None:
        raise InputError(f"unknown UDP transport {kind!r}; choose one of {', '.join(PACINGS)}")
    return UdpSimulatorTransport(pacing(), controller_name, config, options, computer)
