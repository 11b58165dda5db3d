"""What the lockstep and real-time transports share: start/close, answers, outputs, report.

start() opens the simulator's socket (and the tlog), puts a UdpRelay in between when an
impairment is asked for, spawns `quadcosim controller --connect <our socket>` unless an external
controller endpoint is given, and waits (bounded) for the controller's HEARTBEAT. close() stops
the child, the relay and the socket, and writes the link report when a report path is set.
"""

from __future__ import annotations

import json
import time
from collections import OrderedDict
from pathlib import Path

import numpy as np

from quadcosim.contract import ActuatorOutput, Command, ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.mixer import Mixer
from quadcosim.errors import FlightFailed, SetupError
from quadcosim.link import codec
from quadcosim.link.config_json import config_to_json
from quadcosim.link.controller_process import SUMMARY_PREFIX
from quadcosim.link.link_stats import LinkStats, json_ready
from quadcosim.link.options import TransportOptions
from quadcosim.link.relay_process import RelayProcess
from quadcosim.link.setpoint_stream import SetpointStream
from quadcosim.link.signing import SigningConfig
from quadcosim.link.sim_link import SimulatorLink
from quadcosim.link.spawn import ControllerChild, controller_command
from quadcosim.link.timing import LOCKSTEP_SPIN_S, REALTIME_SPIN_PERIODS
from quadcosim.link.tlog import TlogWriter
from quadcosim.link.udp import Address, format_address, parse_address
from quadcosim.units import NS_PER_S, US_PER_S

HELLO_PERIOD_S = 0.2
"""Before an external controller has answered, our HEARTBEAT goes out this often."""
CONNECT_POLL_S = 0.05
MAX_TRACKED = 4096
"""ODOMETRY send times kept while waiting for their answers (older ones count as lost)."""
MAX_ANSWERS_KEPT = 64
CONTROLLER_LOG_FILE = "controller.log"
STRAGGLER_FACTOR = 2.0
STRAGGLER_MARGIN_S = 0.05
STRAGGLER_MAX_S = 0.5
"""At close, wait up to STRAGGLER_FACTOR x the largest latency seen + the margin (at most the
max) after the last ODOMETRY for answers still in flight."""


class LinkLostError(FlightFailed):
    """The controller stopped answering; the message names the step and its time."""


class ControllerConnectError(SetupError):
    """The controller never announced itself (no HEARTBEAT in time, or its process exited)."""


class UdpTransportBase:
    """The simulator side of a MAVLink/UDP flight (subclasses implement exchange())."""

    name = "udp"
    lockstep = False

    def __init__(
        self, controller_name: str, config: ControllerConfig, options: TransportOptions
    ) -> None:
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
        self.link: SimulatorLink | None = None
        self.child: ControllerChild | None = None
        self.relay: RelayProcess | None = None
        self.f_max = config.vehicle.max_rotor_thrust_n
        self.mixer = Mixer(config.vehicle)
        self.failsafe_thrusts_n = np.full(4, config.vehicle.hover_thrust_n / 4.0)
        self._tlog: TlogWriter | None = None
        self._stream: SetpointStream | None = None
        self._sent_ns: OrderedDict[int, int] = OrderedDict()
        self._answers: OrderedDict[int, codec.ActuatorControls] = OrderedDict()
        self.newest: codec.ActuatorControls | None = None
        self.newest_arrival_ns = 0
        self.peer_answered = False
        self._untracked_lost = 0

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
                signing=signing,
                recorder=self._tlog,
                heartbeat_period_s=self.timing.heartbeat_period_s,
                timesync_period_s=self.timing.timesync_period_s,
            )
            self.link.on_answer = self._on_answer
            self.link.open()
            self._stream = SetpointStream(self.link.send)
            if self.endpoint_address is None:
                target = self.link.address
                if options.impairment is not None:
                    target = self._start_relay(target)
                self._spawn(target)
            self._wait_connected()
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Stop the controller child, relay, socket and tlog; write the report. Safe twice."""
        self._collect_stragglers()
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
        link = self.link
        if link is None or not link.socket.is_open or not self._sent_ns:
            return
        newest_sent = next(reversed(self._sent_ns.values()))
        latency_s = max(self.stats.latency_ns, default=0) / NS_PER_S
        until_s = newest_sent / NS_PER_S + min(
            STRAGGLER_FACTOR * latency_s + STRAGGLER_MARGIN_S, STRAGGLER_MAX_S
        )
        remaining_s = until_s - time.monotonic()
        if remaining_s > 0.0:
            link.pump(remaining_s, 0.0, lambda: not self._sent_ns)

    def _start_relay(self, target: Address) -> Address:
        self.relay = RelayProcess(target, self.options.impairment, self.options.impairment_seed)
        return self.relay.start()

    def _spawn(self, target: Address) -> None:
        timing, options = self.timing, self.options
        arguments = [
            "--controller",
            self.controller_name,
            "--connect",
            format_address(target),
            "--exit-with-parent",
            "--state-timeout-s",
            repr(timing.controller_state_timeout_s),
            "--spin-us",
            str(round(self.controller_spin_s() * US_PER_S)),
            "--config-json",
            config_to_json(self.config),
        ]
        if self.lockstep:
            arguments.append("--lockstep")
        if options.signing_key is not None:
            arguments += ["--signing-key", str(options.signing_key)]
        log_path = (
            Path(options.tlog_path).parent / CONTROLLER_LOG_FILE
            if options.tlog_path is not None
            else None
        )
        self.child = ControllerChild(controller_command(arguments), log_path)
        self.child.start()

    def controller_spin_s(self) -> float:
        """The spawned controller's busy-poll window [s] (LinkTiming.controller_spin_s)."""
        if self.timing.controller_spin_s is not None:
            return self.timing.controller_spin_s
        if self.lockstep:
            return LOCKSTEP_SPIN_S
        return REALTIME_SPIN_PERIODS * self.config.control_period_s

    def _wait_connected(self) -> None:
        link, timing = self.link, self.timing
        deadline = time.monotonic() + timing.connect_timeout_s
        next_hello = 0.0
        while link.peer_status is None:
            now = time.monotonic()
            if self.child is not None and not self.child.alive():
                raise ControllerConnectError(
                    f"the controller process exited with code "
                    f"{self.child.returncode()} before it answered: "
                    f"{self.child.tail()}"
                )
            if now >= deadline:
                where = (
                    format_address(self.endpoint_address)
                    if self.endpoint_address
                    else f"process {self.child.pid}"
                )
                raise ControllerConnectError(
                    f"no HEARTBEAT from the controller ({where}) within "
                    f"{timing.connect_timeout_s:g} s"
                )
            if self.endpoint_address is not None and now >= next_hello:
                link.heartbeat()
                next_hello = now + HELLO_PERIOD_S
            link.pump(CONNECT_POLL_S, 0.0, lambda: link.peer_status is not None)

    # -- per step ----------------------------------------------------------------------------
    def begin_step(self, step: int, t_s: float, preview: ReferencePreview) -> None:
        """Housekeeping, then the setpoint rows ODOMETRY(step) needs (the window if new peer)."""
        link = self.link
        link.step, link.t_s = step, t_s
        link.housekeeping()
        if link.peer_changed:
            link.peer_changed = False
            self.peer_answered = False
            self._stream.resend(preview, self.lead_rows - 1)
        else:
            self._stream.send_new(preview, self.lead_rows - 1)

    def send_state(self, time_us: int, state: VehicleState, preview: ReferencePreview) -> None:
        """ODOMETRY, then the one new row the next step needs (sent while the controller works)."""
        sent_ns = self.link.send(codec.odometry_message(time_us, state))
        if time_us not in self._sent_ns:
            self._sent_ns[time_us] = sent_ns
            if len(self._sent_ns) > MAX_TRACKED:
                self._sent_ns.popitem(last=False)
                self._untracked_lost += 1
        self._stream.send_new(preview, self.lead_rows)

    def resend(self, time_us: int, state: VehicleState, preview: ReferencePreview) -> None:
        """The whole setpoint window and ODOMETRY again (a lost packet or a new controller)."""
        self._stream.resend(preview, self.lead_rows)
        self.send_state(time_us, state, preview)

    def answered(self, time_us: int) -> bool:
        return time_us in self._answers

    def _on_answer(self, controls: codec.ActuatorControls, arrival_ns: int) -> None:
        t_us = controls.time_us
        sent_ns = self._sent_ns.pop(t_us, None)
        if sent_ns is None:
            newest = self.newest.time_us if self.newest is not None else -1
            if t_us in self._answers or t_us <= newest:
                self.stats.duplicate_answers += 1
            else:
                self.stats.unexpected_answers += 1
            return
        self.stats.latency_ns.append(arrival_ns - sent_ns)
        self.stats.answered_steps += 1
        self.peer_answered = True
        self._answers[t_us] = controls
        while len(self._answers) > MAX_ANSWERS_KEPT:
            self._answers.popitem(last=False)
        if self.newest is None or t_us > self.newest.time_us:
            self.newest, self.newest_arrival_ns = controls, arrival_ns
        else:
            self.stats.stale_answers += 1

    def output(self, controls: codec.ActuatorControls, internals_wait_s: float) -> ActuatorOutput:
        """Rotor thrusts of an answer plus its command (from DEBUG_FLOAT_ARRAY when it came)."""
        fractions = controls.rotor_fractions if controls.armed else np.zeros(4)
        thrusts = codec.rotor_thrusts(fractions, self.f_max)
        link, t_us = self.link, controls.time_us
        internals = link.internals.get(t_us)
        if internals is None and link.peer_sends_internals is not False and internals_wait_s > 0:
            link.pump(internals_wait_s, self.timing.spin_s, lambda: t_us in link.internals)
            internals = link.internals.get(t_us)
        if internals is not None:
            return ActuatorOutput(thrusts, internals.command, internals.controller_ms)
        if link.peer_sends_internals is None:
            link.peer_sends_internals = False
            self.stats.event(
                "no-internals",
                link.step,
                link.t_s,
                "the controller sends no DEBUG_FLOAT_ARRAY; diagnostics unknown",
            )
        controller_ms = 0.0 if link.peer_sends_internals else float("nan")
        if link.peer_sends_internals:
            self.stats.internals_missing += 1
        return ActuatorOutput(thrusts, Command(self.mixer.thrust_torque(thrusts)), controller_ms)

    def child_exit_detail(self) -> str:
        """'; the controller process exited with code N' when the spawned child died, else ''."""
        if self.child is not None and not self.child.alive():
            return f"; the controller process exited with code {self.child.returncode()}"
        return ""

    # -- report ------------------------------------------------------------------------------
    @property
    def lost_steps(self) -> int:
        """ODOMETRY messages that never got their answer."""
        return len(self._sent_ns) + self._untracked_lost

    def report(self) -> dict:
        """The link report: stats, packet counts of every layer, relay and child summary."""
        out = {"transport": self.name, "controller": self.controller_name}
        out.update(self.stats.report())
        if self.link is not None:
            counters = self.link.endpoint.counters
            out["packets"] = {
                "sent": counters.packets_sent,
                "accepted": counters.packets_accepted,
                "rejected": counters.dropped + self.link.foreign_address,
                "lost": self.lost_steps,
            }
            out["link_counters"] = counters.as_dict()
            out["udp_counters"] = vars(self.link.socket.counters).copy()
            out["foreign_address"] = self.link.foreign_address
        if self.relay is not None and self.relay.counters is not None:
            out["relay"] = self.relay.counters
        if self.child is not None:
            out["controller_process"] = {
                "pid": self.child.pid,
                "returncode": self.child.returncode(),
                "summary": _child_summary(self.child.output()),
            }
        return out


def _child_summary(log_text: str) -> dict | None:
    for line in reversed(log_text.splitlines()):
        if line.startswith(SUMMARY_PREFIX):
            try:
                return json.loads(line[len(SUMMARY_PREFIX) :])
            except ValueError:
                return None
    return None
