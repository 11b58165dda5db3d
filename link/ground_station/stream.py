"""The ground-station port: the flight as a vehicle shows itself to a ground station (--gcs).

A FlightObserver (quadcosim.contract): whoever flies opens it, passes it to the flight as an
observer, and closes it. It speaks as the vehicle (system 1, component 1, a quadrotor) with the
true state of the simulation, on a UDP socket of its own that sends to the ground station's
HOST:PORT (where QGroundControl or `mavproxy.py --master udpin:HOST:PORT` listen), so the
control link never sees it and the flight cannot depend on it (a lockstep flight with a ground
station attached is bit-identical to one without).

Streamed (docs/mavlink.md §9), paced by the wall clock: HEARTBEAT at 1 Hz (armed state, mode,
status), ATTITUDE, LOCAL_POSITION_NED and SYS_STATUS at telemetry_hz (and at the first step and
each event, so that even a fast lockstep flight shows), STATUSTEXT for each flight and link
event. What the ground station sends is read between steps (at most every POLL_PERIOD_S): the
requests the protocols define are answered (TIMESYNC; COMMAND_LONG / COMMAND_INT with a
COMMAND_ACK: MAV_CMD_REQUEST_MESSAGE of a streamed message is ACCEPTED and sent, arming and
mode changes DENIED, anything else UNSUPPORTED; MISSION_REQUEST_LIST with MISSION_COUNT 0),
everything else is ignored and counted by type.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import ActuatorOutput, VehicleState
from quadcosim.link.wire import codec, session_messages
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.udp import Address, UdpSocket, format_address
from quadcosim.units import MS_PER_S

LOG = logging.getLogger("quadcosim.link.gcs")
VEHICLE = codec.Identity(
    1, mav.MAV_COMP_ID_AUTOPILOT1, mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_GENERIC
)
"""Who the stream speaks as: the vehicle."""
GCS_MODES = {"inproc": 1, "lockstep": 2, "realtime": 3}
"""HEARTBEAT.custom_mode of the stream: how the flight reaches its controller."""
DEFAULT_TELEMETRY_HZ = 4.0
HEARTBEAT_PERIOD_S = 1.0
POLL_PERIOD_S = 0.02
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
SENSORS = (
    mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
)
STREAMED = {
    mav.MAVLINK_MSG_ID_HEARTBEAT: "HEARTBEAT",
    mav.MAVLINK_MSG_ID_SYS_STATUS: "SYS_STATUS",
    mav.MAVLINK_MSG_ID_ATTITUDE: "ATTITUDE",
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: "LOCAL_POSITION_NED",
}
"""Messages a MAV_CMD_REQUEST_MESSAGE may ask for (message id -> name)."""
REFUSED_COMMANDS = (
    mav.MAV_CMD_COMPONENT_ARM_DISARM,
    mav.MAV_CMD_DO_SET_MODE,
    mav.MAV_CMD_NAV_TAKEOFF,
    mav.MAV_CMD_NAV_LAND,
    mav.MAV_CMD_NAV_RETURN_TO_LAUNCH,
)
"""Commands that would fly the vehicle: DENIED (its controller flies it, not the station)."""
ALL_COMMON_TYPES = frozenset(cls.msgname for cls in mav.mavlink_map.values())
"""Everything a ground station may send passes the endpoint, to be answered or counted."""


@dataclass
class GroundStationCounters:
    """What went to and came from the ground station."""

    messages_sent: int = 0
    telemetry_sent: int = 0
    """Rounds of ATTITUDE + LOCAL_POSITION_NED + SYS_STATUS."""
    statustexts_sent: int = 0
    messages_received: int = 0
    answered: int = 0
    ignored: int = 0
    ignored_types: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict:
        return asdict(self)


class GroundStationStream:
    """Streams the flight to a ground station at `address` (a FlightObserver).

    mode: the flight's transport (GCS_MODES); telemetry_hz: ATTITUDE, LOCAL_POSITION_NED and
    SYS_STATUS per second of wall time; clock: monotonic seconds (injectable for tests).
    Nothing opens before open(); close() says goodbye (disarmed, STANDBY) and closes.
    """

    def __init__(
        self,
        address: Address,
        *,
        mode: str,
        telemetry_hz: float = DEFAULT_TELEMETRY_HZ,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if mode not in GCS_MODES:
            raise ValueError(f"mode must be one of {tuple(GCS_MODES)}, got {mode!r}")
        if not (math.isfinite(telemetry_hz) and telemetry_hz > 0.0):
            raise ValueError(f"telemetry_hz must be finite and > 0, got {telemetry_hz!r}")
        self.address = address
        self.mode = mode
        self.telemetry_period_s = 1.0 / telemetry_hz
        self.clock = clock
        self.counters = GroundStationCounters()
        self.endpoint = MavlinkEndpoint(VEHICLE, accept_types=ALL_COMMON_TYPES)
        self.socket = UdpSocket((address[0] if _is_loopback(address) else "0.0.0.0", 0), address)
        self.armed = False
        self.status = mav.MAV_STATE_STANDBY
        self._state: VehicleState | None = None
        self._t_s = 0.0
        """Simulation time of the latest state [s] (the step's time plus one period)."""
        self._step_t_s = 0.0
        self._period_s = 0.0
        self._load = 0
        self._next_heartbeat_s = 0.0
        self._next_telemetry_s = 0.0
        self._next_poll_s = 0.0

    # -- lifecycle ---------------------------------------------------------------------------
    def open(self) -> None:
        """Open the socket and announce the vehicle (HEARTBEAT, STANDBY)."""
        self.socket.open()
        self._heartbeat()

    def close(self) -> None:
        """A last HEARTBEAT (disarmed, STANDBY) and telemetry, then close; safe twice."""
        if not self.socket.is_open:
            return
        self.armed, self.status = False, mav.MAV_STATE_STANDBY
        self._poll()
        self._heartbeat()
        self._telemetry()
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
        self._state, self._t_s = state, t_s + self._period_s  # the state's own time
        now = self.clock()
        if now < self._next_poll_s and now < self._next_telemetry_s:
            return
        ms, period_ms = output.controller_ms, self._period_s * MS_PER_S
        if math.isfinite(ms) and period_ms > 0.0:  # SYS_STATUS.load: compute per period, ‰
            self._load = min(max(int(1000.0 * ms / period_ms), 0), 1000)
        if now >= self._next_poll_s:
            self._poll()
        if now >= self._next_telemetry_s or self.counters.telemetry_sent == 0:
            self._telemetry()
        if now >= self._next_heartbeat_s:
            self._heartbeat()

    def event(self, kind: str, step: int, t_s: float, message: str) -> None:
        """A flight or link event: the vehicle's state follows it; STATUSTEXT says it."""
        if kind == "started":
            self.armed, self.status = True, mav.MAV_STATE_ACTIVE
        elif kind == "disarmed":
            self.armed, self.status = False, mav.MAV_STATE_CRITICAL
        elif kind == "armed" or kind == "link-restored":
            self.armed, self.status = True, mav.MAV_STATE_ACTIVE
        elif kind == "failsafe":
            self.status = mav.MAV_STATE_CRITICAL
        elif kind in FLIGHT_ENDS:
            self.armed, self.status = False, mav.MAV_STATE_STANDBY
        if not self.socket.is_open:
            return
        severity = STATUSTEXT_SEVERITY.get(kind, mav.MAV_SEVERITY_INFO)
        text = f"{kind} at step {step} (t = {t_s:.2f} s): {message}"
        for msg in session_messages.statustext_messages(severity, text):
            self._send(msg)
            self.counters.statustexts_sent += 1
        self._heartbeat()
        if self._state is not None:
            self._telemetry()
        self._poll()

    # -- sending -----------------------------------------------------------------------------
    def _send(self, msg: mav.MAVLink_message) -> None:
        if self.socket.send(self.endpoint.encode(msg)):
            self.counters.messages_sent += 1

    def _heartbeat(self) -> None:
        self._next_heartbeat_s = self.clock() + HEARTBEAT_PERIOD_S
        self._send(self.heartbeat_message())

    def heartbeat_message(self) -> mav.MAVLink_heartbeat_message:
        """HEARTBEAT of the vehicle: HIL, custom mode = GCS_MODES[mode], armed while flying."""
        base_mode = mav.MAV_MODE_FLAG_HIL_ENABLED | mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base_mode |= codec.ARMED_MODE
        return mav.MAVLink_heartbeat_message(
            VEHICLE.mav_type, VEHICLE.autopilot, base_mode, GCS_MODES[self.mode], self.status, 3
        )

    def _telemetry(self) -> None:
        self._next_telemetry_s = self.clock() + self.telemetry_period_s
        if self._state is None:
            return
        for msg in telemetry_messages(self._t_s, self._state, self.armed, self._load):
            self._send(msg)
        self.counters.telemetry_sent += 1

    # -- receiving ---------------------------------------------------------------------------
    def _poll(self) -> None:
        """Answer what the ground station sent (non-blocking, bounded)."""
        self._next_poll_s = self.clock() + POLL_PERIOD_S
        if not self.socket.is_open:
            return
        for datagram in self.socket.drain(16):
            for msg in self.endpoint.parse(datagram):
                self.counters.messages_received += 1
                self._handle(msg)

    def _handle(self, msg: mav.MAVLink_message) -> None:
        kind = msg.get_type()
        replies: list[mav.MAVLink_message] = []
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            replies = self._command(msg)
        elif kind == "TIMESYNC" and msg.tc1 == 0 and msg.ts1 > 0:
            replies = [mav.MAVLink_timesync_message(time.monotonic_ns(), msg.ts1)]
        elif kind == "MISSION_REQUEST_LIST":
            replies = [
                mav.MAVLink_mission_count_message(
                    msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type
                )
            ]
        if replies:
            self.counters.answered += 1
            for reply in replies:
                self._send(reply)
            return
        self.counters.ignored += 1
        types = self.counters.ignored_types
        if kind in types or len(types) < MAX_IGNORED_TYPES:
            types[kind] = types.get(kind, 0) + 1

    def _command(self, msg: mav.MAVLink_message) -> list[mav.MAVLink_message]:
        command = msg.command
        extra: list[mav.MAVLink_message] = []
        if command == mav.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) in STREAMED:
            result = mav.MAV_RESULT_ACCEPTED
            wanted = int(msg.param1)
            if wanted == mav.MAVLINK_MSG_ID_HEARTBEAT:
                extra = [self.heartbeat_message()]
            elif self._state is not None:
                name = STREAMED[wanted]
                extra = [
                    m
                    for m in telemetry_messages(self._t_s, self._state, self.armed, self._load)
                    if m.get_type() == name
                ]
        elif command in REFUSED_COMMANDS:
            result = mav.MAV_RESULT_DENIED
            extra = session_messages.statustext_messages(
                mav.MAV_SEVERITY_WARNING,
                "refused: the simulated vehicle is flown by its controller, not the ground station",
            )
        else:
            result = mav.MAV_RESULT_UNSUPPORTED
        ack = mav.MAVLink_command_ack_message(
            command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )
        return [ack, *extra]


def telemetry_messages(
    t_s: float, state: VehicleState, armed: bool, load_permille: int = 0
) -> list[mav.MAVLink_message]:
    """ATTITUDE, LOCAL_POSITION_NED and SYS_STATUS for the plant's state at t_s [s].

    Frames as on the control link (docs/mavlink.md §3): NED world, FRD body rates, NED Euler
    angles (roll φ, pitch −θ, yaw π/2 − ψ wrapped into (−π, π]).
    """
    time_ms = min(max(round(t_s * MS_PER_S), 0), codec.UINT32_MAX)
    x, y, z = (float(v) for v in state.position_m)
    vx, vy, vz = (float(v) for v in state.velocity_m_s)
    phi, theta, psi = (float(v) for v in state.euler_rad)
    p, q, r = (float(v) for v in state.body_rates_rad_s)
    yaw = math.remainder(math.pi / 2.0 - psi, 2.0 * math.pi)
    health = SENSORS if armed else SENSORS & ~mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    return [
        mav.MAVLink_attitude_message(time_ms, phi, -theta, yaw, p, -q, -r),
        mav.MAVLink_local_position_ned_message(time_ms, y, x, -z, vy, vx, -vz),
        mav.MAVLink_sys_status_message(
            SENSORS, SENSORS, health, load_permille, 2**16 - 1, -1, -1, 0, 0, 0, 0, 0, 0
        ),
    ]


def _is_loopback(address: Address) -> bool:
    return address[0].startswith("127.") or address[0] in ("localhost", "::1")
