"""The ground-station port: the flight as a vehicle shows itself to a ground station (--gcs).

A FlightObserver (quadcosim.contract): whoever flies opens it, passes it to the flight as an
observer, and closes it. It speaks as the vehicle (system 1, component 1, a PX4 quadrotor) with
the true state of the simulation, on a UDP socket of its own that sends to the ground station's
HOST:PORT (where QGroundControl, MAVSDK's `udpin://HOST:PORT` or `mavproxy.py --master
udpin:HOST:PORT` listen), so the control link never sees it and the flight cannot depend on it
(a lockstep flight with a ground station attached and talking is bit-identical to one without).

Streamed (docs/mavlink.md §9), each message at its own rate of wall time
(vehicle_messages.STREAM_HZ, changed by SET_MESSAGE_INTERVAL), every state message also at the
first step and at each event, so that even a fast lockstep flight shows; STATUSTEXT for each
flight and link event. What the ground station sends is read between steps (at most every
POLL_PERIOD_S) and answered as station_requests says; what needs no answer is counted by type.
With wait_s > 0, open() waits that long for a ground station to speak before the flight starts.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace

from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import ActuatorOutput, VehicleState
from quadcosim.controller.retune import fixed_reason
from quadcosim.link.ground_station import mission, station_requests
from quadcosim.link.ground_station.geodetic import Geodetic
from quadcosim.link.ground_station.station_requests import VehicleData
from quadcosim.link.ground_station.vehicle_messages import (
    BUILDERS,
    VEHICLE,
    Snapshot,
    heartbeat_message,
)
from quadcosim.link.wire import session_messages
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.parameters import (
    config_field,
    param_index,
    param_value_message,
    vehicle_parameters,
)
from quadcosim.link.wire.udp import Address, UdpSocket, format_address
from quadcosim.units import MS_PER_S

LOG = logging.getLogger("quadcosim.link.gcs")
GCS_MODES = ("inproc", "lockstep", "realtime")
"""The transports a stream can watch."""
POLL_PERIOD_S = 0.02
GAIN_ANSWER_TIMEOUT_S = 2.0
"""A forwarded PARAM_SET the controller has not answered by then is reported unchanged."""
GainForwarder = Callable[[str, float, float, Callable[[str, float], None]], bool]
"""(name, old, new, on_value) -> forwarded? (UdpSimulatorTransport.set_gain)."""
MAX_DATAGRAMS_PER_POLL = 64
MAX_IGNORED_TYPES = 64
STATUSTEXT_SEVERITY = {
    "started": mav.MAV_SEVERITY_INFO,
    "completed": mav.MAV_SEVERITY_INFO,
    "interrupted": mav.MAV_SEVERITY_NOTICE,
    "aborted": mav.MAV_SEVERITY_ERROR,
    "diverged": mav.MAV_SEVERITY_CRITICAL,
    "failsafe": mav.MAV_SEVERITY_CRITICAL,
    "abort": mav.MAV_SEVERITY_CRITICAL,
    "disarmed": mav.MAV_SEVERITY_WARNING,
    "resend": mav.MAV_SEVERITY_NOTICE,
}
"""STATUSTEXT severity per event kind; other kinds are INFO."""
FLIGHT_ENDS = ("completed", "aborted", "diverged", "interrupted")
ALL_COMMON_TYPES = frozenset(cls.msgname for cls in mav.mavlink_map.values())
"""Everything a ground station may send passes the endpoint, to be answered or counted."""


@dataclass
class GroundStationCounters:
    """What went to and came from the ground station."""

    messages_sent: int = 0
    telemetry_sent: int = 0
    """LOCAL_POSITION_NED messages sent (one per telemetry round)."""
    statustexts_sent: int = 0
    messages_received: int = 0
    answered: int = 0
    ignored: int = 0
    ignored_types: dict[str, int] = field(default_factory=dict)
    station_heard: bool = False
    """A ground station spoke (any message that parsed)."""

    def as_dict(self) -> dict:
        return asdict(self)


class GroundStationStream:
    """Streams the flight to a ground station at `address` (a FlightObserver).

    mode: the flight's transport (GCS_MODES); data: the flight's home, parameters and mission
    (for_flight builds them from a scenario); initial: the state shown before the first step
    (None: no state messages until then); reference: the trajectory whose sample(t) is the
    setpoint shown (POSITION_TARGET_*; None: none); period_s: the control period [s] (0:
    learnt from the steps, and step 0's state says t = 0); max_thrust_n: the four rotors'
    maximum thrust [N] (VFR_HUD's throttle); wait_s: open() waits this long [s] for a ground
    station to speak; forward_gain: how a PARAM_SET of an in-flight gain reaches the controller
    (None: refused); clock: monotonic seconds (injectable for tests). Nothing opens before
    open(); close() says goodbye (disarmed, STANDBY, HOLD) and closes.
    """

    def __init__(
        self,
        address: Address,
        *,
        mode: str,
        data: VehicleData,
        initial: VehicleState | None = None,
        reference: object | None = None,
        period_s: float = 0.0,
        max_thrust_n: float = math.inf,
        wait_s: float = 0.0,
        forward_gain: GainForwarder | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if mode not in GCS_MODES:
            raise ValueError(f"mode must be one of {GCS_MODES}, got {mode!r}")
        if not (math.isfinite(wait_s) and wait_s >= 0.0):
            raise ValueError(f"wait_s must be finite and >= 0, got {wait_s!r}")
        self.address = address
        self.mode = mode
        self.data = data
        self.max_thrust_n = max_thrust_n
        self.wait_s = wait_s
        self.forward_gain = forward_gain
        self.clock = clock
        self._pending_gains: dict[str, tuple[float, float]] = {}
        """Gain forwarded to the controller -> (its value before, when to give up [s])."""
        self.counters = GroundStationCounters()
        self.endpoint = MavlinkEndpoint(VEHICLE, accept_types=ALL_COMMON_TYPES)
        self.socket = UdpSocket((address[0] if _is_loopback(address) else "0.0.0.0", 0), address)
        self.snap = Snapshot(0.0, initial, self.data.home, reference=reference)
        self._stepped = False
        self._step_t_s = 0.0
        self._period_s = period_s
        self._next_due_s: dict[int, float] = {}
        self._next_poll_s = 0.0

    @classmethod
    def for_flight(
        cls,
        address: Address,
        *,
        mode: str,
        scenario: object,
        config: object,
        wait_s: float = 0.0,
        forward_gain: GainForwarder | None = None,
    ) -> GroundStationStream:
        """The stream of one flight: the scenario's home, reference mission and parameters,
        the controller's gains (config: a ControllerConfig; scenario: a Scenario);
        forward_gain: how a PARAM_SET of a gain reaches the controller (real time)."""
        h = scenario.home
        home = Geodetic(h.latitude_deg, h.longitude_deg, h.altitude_m)
        data = VehicleData(
            home,
            parameters=vehicle_parameters(config, scenario),
            waypoints=mission.reference_waypoints(scenario.trajectory, scenario.duration_s, home),
            mode=mode,
        )
        return cls(
            address,
            mode=mode,
            data=data,
            initial=scenario.initial.state(scenario.trajectory),
            reference=scenario.trajectory,
            period_s=scenario.control_period_s,
            max_thrust_n=4.0 * config.vehicle.max_rotor_thrust_n,
            wait_s=wait_s,
            forward_gain=forward_gain,
        )

    # -- lifecycle ---------------------------------------------------------------------------
    def open(self) -> None:
        """Open the socket, announce the vehicle (HEARTBEAT, STANDBY, HOME_POSITION) and wait
        up to wait_s for a ground station to speak."""
        self.socket.open()
        self._stream(force=True)
        deadline = self.clock() + self.wait_s
        while not self.counters.station_heard and self.clock() < deadline:
            time.sleep(POLL_PERIOD_S)
            self._poll()
            self._stream()
        if self.wait_s > 0.0:
            heard = "heard" if self.counters.station_heard else "no ground station within"
            LOG.info(
                "ground station %s: %s %.1f s", format_address(self.address), heard, self.wait_s
            )

    def close(self) -> None:
        """A last HEARTBEAT (disarmed, STANDBY) and telemetry, then close; safe twice."""
        if not self.socket.is_open:
            return
        self.snap = replace(self.snap, armed=False, in_air=False, status=mav.MAV_STATE_STANDBY)
        self._poll()
        self._stream(force=True)
        LOG.info("ground station %s: %s", format_address(self.address), self.summary())
        self.socket.close()

    def __enter__(self) -> GroundStationStream:
        self.open()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def summary(self) -> str:
        """One line: what was sent and heard."""
        c = self.counters
        ignored = ", ".join(f"{name} {n}" for name, n in sorted(c.ignored_types.items()))
        return (
            f"sent {c.messages_sent} messages ({c.telemetry_sent} telemetry rounds, "
            f"{c.statustexts_sent} STATUSTEXT), heard {c.messages_received}: {c.answered} "
            f"answered, {c.ignored} ignored" + (f" ({ignored})" if ignored else "")
        )

    def report(self) -> dict:
        return {
            "address": format_address(self.address),
            "counters": self.counters.as_dict(),
            "link_counters": self.endpoint.counters.as_dict(),
            "udp_counters": vars(self.socket.counters).copy(),
        }

    # -- FlightObserver ----------------------------------------------------------------------
    def step(self, step: int, t_s: float, state: VehicleState, output: ActuatorOutput) -> None:
        """After each plant step: remember the state; send what is due (wall clock)."""
        if t_s > self._step_t_s:
            self._period_s = t_s - self._step_t_s
        self._step_t_s = t_s
        first, self._stepped = not self._stepped, True
        self.snap = replace(self.snap, t_s=t_s + self._period_s, state=state)  # its own time
        now = self.clock()
        if (
            not first
            and now < self._next_poll_s
            and now < min(self._next_due_s.values(), default=0.0)
        ):
            return
        ms, period_ms = output.controller_ms, self._period_s * MS_PER_S
        if math.isfinite(ms) and period_ms > 0.0:  # SYS_STATUS.load: compute per period, ‰
            load = min(max(int(1000.0 * ms / period_ms), 0), 1000)
            self.snap = replace(self.snap, load_permille=load)
        thrust = float(sum(output.rotor_thrusts_n))
        if math.isfinite(thrust) and self.max_thrust_n > 0.0:
            self.snap = replace(self.snap, throttle=thrust / self.max_thrust_n)
        if now >= self._next_poll_s:
            self._poll()
        self._stream(force=first)

    def event(self, kind: str, step: int, t_s: float, message: str) -> None:
        """A flight or link event: the vehicle's state follows it; STATUSTEXT says it."""
        armed, status = self.snap.armed, self.snap.status
        if kind in ("started", "armed", "link-restored"):
            armed, status = True, mav.MAV_STATE_ACTIVE
        elif kind == "disarmed":
            armed, status = False, mav.MAV_STATE_CRITICAL
        elif kind == "failsafe":
            status = mav.MAV_STATE_CRITICAL
        elif kind in FLIGHT_ENDS:
            armed, status = False, mav.MAV_STATE_STANDBY
        in_air = kind not in FLIGHT_ENDS and (self.snap.in_air or kind == "started")
        self.snap = replace(self.snap, armed=armed, status=status, in_air=in_air)
        if not self.socket.is_open:
            return
        severity = STATUSTEXT_SEVERITY.get(kind, mav.MAV_SEVERITY_INFO)
        text = f"{kind} at step {step} (t = {t_s:.2f} s): {message}"
        for msg in session_messages.statustext_messages(severity, text):
            self._send(msg)
            self.counters.statustexts_sent += 1
        self._stream(force=True)
        self._poll()

    # -- sending -----------------------------------------------------------------------------
    def heartbeat_message(self) -> mav.MAVLink_heartbeat_message:
        """HEARTBEAT of the vehicle as it is now (vehicle_messages.heartbeat_message)."""
        return heartbeat_message(self.snap)

    def _send(self, msg: mav.MAVLink_message | None) -> None:
        if msg is None:
            return
        if self.socket.send(self.endpoint.encode(msg)):
            self.counters.messages_sent += 1
            if msg.get_msgId() == mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
                self.counters.telemetry_sent += 1

    def _stream(self, force: bool = False) -> None:
        """Send each streamed message that is due (force: all of them now)."""
        now = self.clock()
        for message_id, period_s in self.data.intervals_s.items():
            if period_s is None:
                self._next_due_s.pop(message_id, None)
                continue
            if not (force or now >= self._next_due_s.get(message_id, 0.0)):
                continue
            self._send(BUILDERS[message_id](self.snap))
            self._next_due_s[message_id] = now + period_s

    # -- receiving ---------------------------------------------------------------------------
    def _poll(self) -> None:
        """Answer what the ground station sent (non-blocking, bounded)."""
        self._next_poll_s = self.clock() + POLL_PERIOD_S
        if not self.socket.is_open:
            return
        if self._pending_gains:
            self._expire_gains()
        for datagram in self.socket.drain(MAX_DATAGRAMS_PER_POLL):
            for msg in self.endpoint.parse(datagram):
                self.counters.messages_received += 1
                self.counters.station_heard = True
                self._handle(msg)

    def _handle(self, msg: mav.MAVLink_message) -> None:
        if msg.get_type() == "PARAM_SET" and self._forward(msg):
            self.counters.answered += 1
            return
        replies = station_requests.answer(msg, self.data, lambda: self.snap, self.clock())
        if replies:
            self.counters.answered += 1
            for reply in replies:
                self._send(reply)
                self.counters.statustexts_sent += reply.get_type() == "STATUSTEXT"
            return
        self.counters.ignored += 1
        types, kind = self.counters.ignored_types, msg.get_type()
        if kind in types or len(types) < MAX_IGNORED_TYPES:
            types[kind] = types.get(kind, 0) + 1

    # -- gains changed in flight -------------------------------------------------------------
    def _forward(self, msg: mav.MAVLink_message) -> bool:
        """A PARAM_SET of a controller setting that may change in flight, sent on to the
        controller (real time), which takes it or says why not; False: not forwarded (answered
        as any PARAM_SET, station_requests.param_answer says why)."""
        name = str(msg.param_id).rstrip("\x00")
        index = param_index(self.data.parameters, name, -1)
        value = float(msg.param_value)
        if self.forward_gain is None or index is None or not math.isfinite(value):
            return False
        field = config_field(self.data.parameters[index].source)
        if field is None or fixed_reason(field[0]) is not None:
            return False
        old = self.data.parameters[index].value
        if not self.forward_gain(name, old, value, self._gain_answered):
            return False
        self._pending_gains[name] = (old, self.clock() + GAIN_ANSWER_TIMEOUT_S)
        return True

    def _gain_answered(self, name: str, value: float) -> None:
        """The controller's PARAM_VALUE: the parameter changes, the station hears it."""
        self._pending_gains.pop(name, None)
        index = param_index(self.data.parameters, name, -1)
        if index is None:
            return
        parameters = list(self.data.parameters)
        parameters[index] = replace(parameters[index], value=value)
        self.data.parameters = tuple(parameters)
        self._send(param_value_message(self.data.parameters, index))

    def _expire_gains(self) -> None:
        """A forwarded PARAM_SET the controller did not take in time: unchanged, and why."""
        now = self.clock()
        for name, (old, give_up_s) in list(self._pending_gains.items()):
            if now >= give_up_s:
                del self._pending_gains[name]
                index = param_index(self.data.parameters, name, -1)
                self._send(param_value_message(self.data.parameters, index))
                text = f"PARAM_SET {name}: not answered, still {old:g}"
                for msg in session_messages.statustext_messages(mav.MAV_SEVERITY_WARNING, text):
                    self._send(msg)


def _is_loopback(address: Address) -> bool:
    return address[0].startswith("127.") or address[0] in ("localhost", "::1")
