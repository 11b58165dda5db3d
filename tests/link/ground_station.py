"""A pymavlink ground station for the --gcs tests: listens, asks, records, prints a summary.

    python ground_station.py SECONDS [FLOOD]

Binds 127.0.0.1:0 and prints `listening on HOST:PORT`; a flight streams to that address. When it
first hears the vehicle it sends what a ground station sends on connecting (its HEARTBEAT, a
MAV_CMD_REQUEST_MESSAGE for ATTITUDE, HOME_POSITION and an unknown message, an arm command, an
unknown command, PARAM_REQUEST_LIST, a PARAM_SET, a PARAM_REQUEST_READ of an index that does not
exist, MISSION_REQUEST_LIST, an FTP request, a TIMESYNC request and a junk datagram). It stops
SECONDS after starting, or shortly after a STATUSTEXT says the flight ended, and prints one JSON
line of what it saw. With FLOOD it then sends that many more datagrams at once: parameter lists,
requests for messages, parameters and mission items that do not exist, truncated packets, junk.
"""

import json
import socket
import sys
import time

from pymavlink.dialects.v20 import common as mav

ENDS = ("completed at", "aborted at", "diverged at", "interrupted at")
LINGER_S = 0.3


def main() -> None:
    seconds = float(sys.argv[1])
    flood = int(sys.argv[2]) if len(sys.argv) > 2 else 0
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.05)
    link = mav.MAVLink(None, 255, mav.MAV_COMP_ID_MISSIONPLANNER)
    link.robust_parsing = True
    print(f"listening on 127.0.0.1:{sock.getsockname()[1]}", flush=True)
    seen = {
        "heartbeats": [],
        "positions": [],
        "attitudes": [],
        "sys_status": 0,
        "statustexts": [],
        "acks": [],
        "timesync_responses": 0,
        "mission_counts": [],
        "param_values": [],
        "globals": [],
        "homes": 0,
        "ftp": [],
        "targets": [],
        "other": {},
    }
    vehicle, asked, stop_at = None, False, time.monotonic() + seconds
    while time.monotonic() < stop_at:
        try:
            data, sender = sock.recvfrom(4096)
        except TimeoutError:
            continue
        vehicle = sender
        for msg in link.parse_buffer(data) or []:
            record(seen, msg)
            if msg.get_type() == "STATUSTEXT" and msg.text.startswith(ENDS):
                stop_at = min(stop_at, time.monotonic() + LINGER_S)
        if not asked:
            asked = True
            for request in requests():
                sock.sendto(request.pack(link), vehicle)
            sock.sendto(b"\xfd\x09junk that is no packet", vehicle)
            burst = flood_datagrams(link)
            for k in range(flood):
                sock.sendto(burst[k % len(burst)], vehicle)
    print(json.dumps(seen), flush=True)


def flood_datagrams(link) -> list[bytes]:
    """What a misbehaving ground station floods with: each answered with an error or nothing."""
    unknown = mav.MAVLink_command_long_message(
        1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 60000, 0, 0, 0, 0, 0, 0
    )
    packets = [
        mav.MAVLink_param_request_list_message(1, 1).pack(link),
        unknown.pack(link),
        mav.MAVLink_param_request_read_message(1, 1, b"NO_SUCH_PARAM", -1).pack(link),
        mav.MAVLink_mission_request_int_message(1, 1, 9999, 0).pack(link),
        mav.MAVLink_command_long_message(1, 1, 65000, 0, 0, 0, 0, 0, 0, 0, 0).pack(link),
    ]
    return packets + [p[: len(p) // 2] for p in packets] + [bytes(range(256))]


def requests() -> list:
    def command(cmd, p1=0.0):
        return mav.MAVLink_command_long_message(1, 1, cmd, 0, p1, 0, 0, 0, 0, 0, 0)

    return [
        mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3),
        command(mav.MAV_CMD_REQUEST_MESSAGE, float(mav.MAVLINK_MSG_ID_ATTITUDE)),
        command(mav.MAV_CMD_REQUEST_MESSAGE, float(mav.MAVLINK_MSG_ID_HOME_POSITION)),
        command(mav.MAV_CMD_REQUEST_MESSAGE, 60000.0),
        command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0),
        command(mav.MAV_CMD_DO_SET_SERVO, 1.0),
        mav.MAVLink_param_request_list_message(1, 1),
        mav.MAVLink_param_set_message(1, 1, b"PID_KP", 99.0, mav.MAV_PARAM_TYPE_REAL32),
        mav.MAVLink_param_request_read_message(1, 1, b"", 9999),
        mav.MAVLink_file_transfer_protocol_message(0, 1, 1, [7, 0, 0, 4] + [0] * 247),
        mav.MAVLink_mission_request_list_message(1, 1, 0),
        mav.MAVLink_timesync_message(0, time.monotonic_ns()),
    ]


def record(seen: dict, msg) -> None:
    kind = msg.get_type()
    if kind == "HEARTBEAT":
        armed = bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        seen["heartbeats"].append(
            [msg.get_srcSystem(), msg.type, armed, msg.custom_mode, msg.system_status]
        )
    elif kind == "LOCAL_POSITION_NED":
        seen["positions"].append([msg.time_boot_ms, msg.x, msg.y, msg.z])
    elif kind == "ATTITUDE":
        seen["attitudes"].append([msg.time_boot_ms, msg.roll, msg.pitch, msg.yaw])
    elif kind == "SYS_STATUS":
        seen["sys_status"] += 1
    elif kind == "STATUSTEXT":
        seen["statustexts"].append(msg.text)
    elif kind == "COMMAND_ACK":
        seen["acks"].append([msg.command, msg.result])
    elif kind == "TIMESYNC" and msg.tc1 != 0:
        seen["timesync_responses"] += 1
    elif kind == "MISSION_COUNT":
        seen["mission_counts"].append(msg.count)
    elif kind == "PARAM_VALUE":
        seen["param_values"].append(
            [msg.param_id, msg.param_value, msg.param_count, msg.param_index]
        )
    elif kind == "GLOBAL_POSITION_INT":
        seen["globals"].append([msg.time_boot_ms, msg.lat, msg.lon, msg.alt, msg.relative_alt])
    elif kind == "POSITION_TARGET_LOCAL_NED":
        seen["targets"].append([msg.time_boot_ms, msg.x, msg.y, msg.z])
    elif kind == "HOME_POSITION":
        seen["homes"] += 1
    elif kind == "FILE_TRANSFER_PROTOCOL":
        seen["ftp"].append(list(msg.payload[:6]))
    else:
        seen["other"][kind] = seen["other"].get(kind, 0) + 1


if __name__ == "__main__":
    main()
