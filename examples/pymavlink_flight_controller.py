#!/usr/bin/env python3
"""A flight controller written only against docs/mavlink.md: pymavlink and numpy, no quadcosim.

The template for plugging in your own controller (docs/mavlink.md §10 walks through it):

    python examples/pymavlink_flight_controller.py --listen 127.0.0.1:14560
    quadcosim sim --scenario figure8 --controller-endpoint 127.0.0.1:14560 --out DIR
    quadcosim sim --scenario figure8 --controller-endpoint 127.0.0.1:14560 \\
        --transport realtime --out DIR

It serves any number of flights, one at a time (the session handshake), answers every ODOMETRY
with HIL_ACTUATOR_CONTROLS and DEBUG_FLOAT_ARRAY in one datagram, sends HEARTBEAT at 1 Hz and
answers TIMESYNC. The control law is a geometric tracking controller (Lee, Leok, McClamroch
2010) worked in MAVLink's own frames, local NED and body FRD, so nothing is converted: a PD
position loop with the reference acceleration fed forward gives the thrust vector, its
direction and the heading setpoint give the attitude, and an attitude PD gives the torques.
The vehicle constants below are the plant's nominal ones (docs/mavlink.md §10).
"""

from __future__ import annotations

import argparse
import math
import select
import signal
import socket
import sys
import time

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

# -- the vehicle (nominal plant parameters) ------------------------------------------------------
MASS_KG = 1.400
GRAVITY_M_S2 = 9.810
INERTIA_KG_M2 = np.array([0.023, 0.023, 0.046])  # about body x, y, z
ARM_M = 0.225
TORQUE_COEFF_M = 0.016  # rotor reaction torque per unit thrust
F_MAX_N = MASS_KG * GRAVITY_M_S2 * 2.0 / 4.0  # thrust-to-weight 2

# -- gains ---------------------------------------------------------------------------------------
KP_POS = np.array([9.0, 9.0, 12.0])  # [1/s^2]
KD_POS = np.array([5.4, 5.4, 6.5])  # [1/s]
KI_POS = np.array([1.0, 1.0, 2.0])  # [1/s^3], integral clamped to I_LIMIT
I_LIMIT_M_S = 0.5
KR = INERTIA_KG_M2 * np.array([20.0**2, 20.0**2, 8.0**2])  # attitude: 20 rad/s, yaw 8 rad/s
KW = INERTIA_KG_M2 * 2.0 * 0.9 * np.array([20.0, 20.0, 8.0])

# -- the contract (docs/mavlink.md) --------------------------------------------------------------
SYSTEM_ID, COMPONENT_ID = 1, mavlink.MAV_COMP_ID_AUTOPILOT1
SIMULATOR_SYSTEM_ID = 255
SESSION_START, SESSION_END = mavlink.MAV_CMD_USER_1, mavlink.MAV_CMD_USER_2
LOCKSTEP_MODE = 1
HIL = mavlink.MAV_MODE_FLAG_HIL_ENABLED
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
STATE_TIMEOUT_S = 0.5
MAX_DATAGRAM = 4096


def rotation(q: np.ndarray) -> np.ndarray:
    """Body FRD -> local NED rotation matrix of the unit quaternion q = (w, x, y, z)."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def vee(m: np.ndarray) -> np.ndarray:
    """The vector of a skew-symmetric matrix."""
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


class Controller:
    """Position and attitude control in NED / FRD; update() returns f_i / f_max (4,)."""

    def __init__(self) -> None:
        self.integral = np.zeros(3)
        self.last_t_s: float | None = None

    def reset(self) -> None:
        self.integral[:] = 0.0
        self.last_t_s = None

    def update(self, t_s: float, odometry, row) -> tuple[np.ndarray, np.ndarray]:
        """(rotor fractions (4,), U1..U4 in the plant's body FLU) for one ODOMETRY."""
        r = rotation(np.array(odometry.q, dtype=float))
        position = np.array([odometry.x, odometry.y, odometry.z])
        velocity = np.array([odometry.vx, odometry.vy, odometry.vz])
        if odometry.child_frame_id == mavlink.MAV_FRAME_BODY_FRD:
            velocity = r @ velocity  # ODOMETRY carries the velocity in body FRD
        rates = np.array([odometry.rollspeed, odometry.pitchspeed, odometry.yawspeed])
        dt = 0.0 if self.last_t_s is None else max(t_s - self.last_t_s, 0.0)
        self.last_t_s = t_s

        error = np.array([row.x, row.y, row.z]) - position
        self.integral = np.clip(self.integral + error * dt, -I_LIMIT_M_S, I_LIMIT_M_S)
        accel = (
            np.array([row.afx, row.afy, row.afz])
            + KP_POS * error
            + KD_POS * (np.array([row.vx, row.vy, row.vz]) - velocity)
            + KI_POS * self.integral
        )
        force = MASS_KG * (accel - np.array([0.0, 0.0, GRAVITY_M_S2]))  # NED, gravity is +z
        z_body = -force / np.linalg.norm(force)  # thrust acts along -z of FRD
        heading = np.array([math.cos(row.yaw), math.sin(row.yaw), 0.0])
        y_body = np.cross(z_body, heading)
        y_body /= np.linalg.norm(y_body)
        desired = np.column_stack([np.cross(y_body, z_body), y_body, z_body])
        thrust_n = float(-force @ r[:, 2])

        attitude_error = 0.5 * vee(desired.T @ r - r.T @ desired)
        torque_frd = -KR * attitude_error - KW * rates + np.cross(rates, INERTIA_KG_M2 * rates)
        # the plant's body frame is FLU: U2 = tau_x, U3 = -tau_y, U4 = -tau_z
        u = np.array([thrust_n, torque_frd[0], -torque_frd[1], -torque_frd[2]])
        return np.clip(mix(u) / F_MAX_N, 0.0, 1.0), u


def mix(u: np.ndarray) -> np.ndarray:
    """Rotor thrusts f1..f4 [N] for U1..U4 (FLU): rotor 1 front, 2 left, 3 back, 4 right;
    U1 = sum f, U2 = l (f2 - f4), U3 = l (f3 - f1), U4 = k_m (f1 - f2 + f3 - f4)."""
    quarter, roll, pitch = u[0] / 4.0, u[1] / (2 * ARM_M), u[2] / (2 * ARM_M)
    yaw = u[3] / (4 * TORQUE_COEFF_M)
    return np.array(
        [quarter - pitch + yaw, quarter + roll - yaw, quarter + pitch + yaw, quarter - roll - yaw]
    )


class FlightController:
    """The UDP loop: sessions, setpoints, answers, HEARTBEAT, TIMESYNC."""

    def __init__(self, listen: tuple[str, int]) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(listen)
        self.mav = mavlink.MAVLink(None, SYSTEM_ID, COMPONENT_ID)
        self.mav.robust_parsing = True
        self.controller = Controller()
        self.peer: tuple[str, int] | None = None
        self.session_id = 0
        self.lockstep = True
        self.flying = False
        self.uses_sessions = False  # once a session start came, only a session starts a flight
        self.rows: dict[int, object] = {}  # SET_POSITION_TARGET_LOCAL_NED by time_boot_ms
        self.newest_us = -1
        self.answered_us = -1
        self.answer = b""
        self.last_state_s = 0.0
        self.next_heartbeat_s = 0.0
        self.running = True

    def begin_flight(self) -> None:
        self.controller.reset()
        self.rows.clear()
        self.newest_us = self.answered_us = -1
        self.answer = b""
        self.flying = True

    def serve(self) -> None:
        while self.running:
            now = time.monotonic()
            if self.flying and self.answered_us >= 0 and now - self.last_state_s > STATE_TIMEOUT_S:
                self.flying = False  # no state: disarm, wait for the next flight
            if now >= self.next_heartbeat_s:
                self.heartbeat()
            ready, _, _ = select.select([self.sock], [], [], 0.05)
            if ready:
                data, sender = self.sock.recvfrom(MAX_DATAGRAM + 1)
                if len(data) <= MAX_DATAGRAM:
                    self.handle(data, sender)

    def handle(self, data: bytes, sender: tuple[str, int]) -> None:
        try:
            messages = self.mav.parse_buffer(data) or []
        except Exception:  # junk never stops the loop
            return
        for msg in messages:
            if msg.get_type() == "BAD_DATA" or msg.get_srcSystem() != SIMULATOR_SYSTEM_ID:
                continue
            if self.peer is None or (sender != self.peer and not self.flying):
                self.peer = sender  # idle: whoever calls; flying: only our simulator
            if sender != self.peer:
                if msg.get_type() == "HEARTBEAT":
                    self.send([self.heartbeat_message()], sender)
                continue
            self.dispatch(msg)

    def dispatch(self, msg) -> None:
        kind = msg.get_type()
        if kind == "COMMAND_LONG":
            self.command(msg)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            if not self.flying and not self.uses_sessions:
                self.begin_flight()  # a simulator that does not speak sessions
            if self.flying:
                self.rows[msg.time_boot_ms] = msg
        elif kind == "ODOMETRY":
            self.odometry(msg)
        elif kind == "TIMESYNC" and msg.tc1 == 0 and msg.ts1 > 0:
            self.send([mavlink.MAVLink_timesync_message(time.monotonic_ns(), msg.ts1)])

    def command(self, msg) -> None:
        """Session start / end (param1 = session id); any other command is unsupported."""
        result, session_id = mavlink.MAV_RESULT_UNSUPPORTED, 0
        if msg.command in (SESSION_START, SESSION_END) and math.isfinite(msg.param1):
            session_id = int(msg.param1)
            result = mavlink.MAV_RESULT_ACCEPTED
            if msg.command == SESSION_END:
                if session_id == self.session_id:
                    self.flying = False  # disarm quietly, wait for the next flight
                else:
                    result = mavlink.MAV_RESULT_DENIED
            elif int(msg.param3) % 1000 or msg.param3 <= 0:
                result = mavlink.MAV_RESULT_DENIED  # time_boot_ms carries whole ms only
            elif session_id != self.session_id:  # a new flight (a resend changes nothing)
                self.uses_sessions = True
                self.session_id = session_id
                self.lockstep = int(msg.param2) == LOCKSTEP_MODE
                self.begin_flight()
        ack = mavlink.MAVLink_command_ack_message(
            msg.command, result, 0, session_id, SIMULATOR_SYSTEM_ID, 0
        )
        self.send([ack])

    def odometry(self, msg) -> None:
        if not self.flying:
            if self.uses_sessions:
                return  # between flights: only a session start begins the next
            self.begin_flight()
        t_us = msg.time_usec
        if t_us < self.newest_us:
            return  # older than the newest state: ignore
        if t_us == self.answered_us:
            self.sock.sendto(self.answer, self.peer)  # the same answer again, not recomputed
            return
        self.newest_us, self.last_state_s = t_us, time.monotonic()
        now_ms = round(t_us / 1000)
        for old in [ms for ms in self.rows if ms < now_ms - 1000]:
            del self.rows[old]
        earlier = [ms for ms in self.rows if ms <= now_ms]
        if not earlier:
            return  # no reference yet: the simulator resends
        row = self.rows[max(earlier)]
        started = time.perf_counter()
        fractions, u = self.controller.update(t_us / 1e6, msg, row)
        controller_ms = (time.perf_counter() - started) * 1000.0
        controls = [*fractions.tolist(), *([0.0] * 12)]
        flags = mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP if self.lockstep else 0
        internals = [math.nan, 0.0, 0.0, controller_ms, math.nan, math.nan, math.nan]
        internals += [*u.tolist(), *([0.0] * 47)]
        self.answered_us = t_us
        self.answer = self.send(
            [
                mavlink.MAVLink_hil_actuator_controls_message(t_us, controls, HIL | ARMED, flags),
                mavlink.MAVLink_debug_float_array_message(t_us, b"QCS_CTRL", 1, internals),
            ]
        )

    def heartbeat_message(self):
        armed = self.flying and self.answered_us >= 0
        status = mavlink.MAV_STATE_ACTIVE if armed else mavlink.MAV_STATE_STANDBY
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_QUADROTOR,
            mavlink.MAV_AUTOPILOT_GENERIC,
            HIL | (ARMED if armed else 0),
            0,
            status,
            3,
        )

    def heartbeat(self) -> None:
        self.next_heartbeat_s = time.monotonic() + 1.0
        if self.peer is not None:
            self.send([self.heartbeat_message()])

    def send(self, messages, to: tuple[str, int] | None = None) -> bytes:
        """Pack messages into one datagram and send it to `to` (default: the simulator)."""
        datagram = b"".join(m.pack(self.mav) for m in messages)
        target = to or self.peer
        if target is not None:
            try:
                self.sock.sendto(datagram, target)
            except OSError:
                pass  # the simulator is gone: it will come back or not
        return datagram


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--listen", default="127.0.0.1:14560", metavar="HOST:PORT")
    args = parser.parse_args()
    host, _, port = args.listen.rpartition(":")
    if not host or not port.isdigit():
        parser.error(f"--listen must be HOST:PORT, got {args.listen!r}")
    fc = FlightController((host, int(port)))
    signal.signal(signal.SIGTERM, lambda *_: setattr(fc, "running", False))
    print(f"listening on {host}:{fc.sock.getsockname()[1]}", flush=True)
    try:
        fc.serve()
    except KeyboardInterrupt:
        pass
    fc.sock.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
