"""A controller process that answers wrongly in one chosen way, for the loop-in error tests.

    python faulty_controller.py MODE [--disarm-at-step N]

MODE: echo-off (time_usec + 1 ms), newtons (controls in N, not fractions), nan (NaN controls),
sysid2 (system id 2), mavlink1 (MAVLink 1 framing), disarm (armed bit cleared from step N on),
good (a correct hover answer). It listens on 127.0.0.1:0, prints `listening on HOST:PORT`,
answers HEARTBEAT with HEARTBEAT, a session start with COMMAND_ACK UNSUPPORTED (it knows no
sessions, like a controller written before them), and each ODOMETRY with HIL_ACTUATOR_CONTROLS
at the hover thrust (no DEBUG_FLOAT_ARRAY). pymavlink only; runs until killed.
"""

import math
import socket
import sys

from pymavlink.dialects.v20 import common as mav

HOVER_FRACTION = 0.5  # thrust-to-weight 2: hover is half of f_max
HIL_ARMED = (
    mav.MAV_MODE_FLAG_HIL_ENABLED
    | mav.MAV_MODE_FLAG_SAFETY_ARMED
    | mav.MAV_MODE_FLAG_GUIDED_ENABLED
)


def main() -> None:
    mode = sys.argv[1]
    disarm_at = int(sys.argv[3]) if len(sys.argv) > 3 else 50
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    link = mav.MAVLink(None, 2 if mode == "sysid2" else 1, 1)
    link.robust_parsing = True
    if mode == "mavlink1":
        link.WIRE_PROTOCOL_VERSION = "1.0"
    print(f"listening on 127.0.0.1:{sock.getsockname()[1]}", flush=True)
    while True:
        data, sender = sock.recvfrom(4096)
        for msg in link.parse_buffer(data) or []:
            reply = answer(mode, msg, disarm_at)
            if reply is not None:
                sock.sendto(reply.pack(link, force_mavlink1=mode == "mavlink1"), sender)


def answer(mode: str, msg, disarm_at: int):
    kind = msg.get_type()
    if kind == "HEARTBEAT":
        return mav.MAVLink_heartbeat_message(
            mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_GENERIC, HIL_ARMED, 0, 4, 3
        )
    if kind == "COMMAND_LONG":
        return mav.MAVLink_command_ack_message(msg.command, mav.MAV_RESULT_UNSUPPORTED, 0, 0, 0, 0)
    if kind != "ODOMETRY":
        return None
    time_us, controls, mode_flags = msg.time_usec, [HOVER_FRACTION] * 4, HIL_ARMED
    if mode == "echo-off":
        time_us += 1000
    elif mode == "newtons":
        controls = [3.43, 3.43, 3.43, 3.43]
    elif mode == "nan":
        controls = [math.nan] * 4
    elif mode == "disarm" and time_us >= disarm_at * 10_000:
        mode_flags = mav.MAV_MODE_FLAG_HIL_ENABLED
    return mav.MAVLink_hil_actuator_controls_message(
        time_us, controls + [0.0] * 12, mode_flags, mav.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
    )


if __name__ == "__main__":
    main()
