"""A pymavlink ground station that changes gains during a real-time flight, prints what it saw.

    python gain_station.py SECONDS AT_MS NAME=VALUE [NAME=VALUE ...]

Binds 127.0.0.1:0 and prints `listening on HOST:PORT`; a flight streams to that address. It
sends a HEARTBEAT when it first hears the vehicle (so a flight that waits for a ground station
starts), and once the vehicle's ATTITUDE says AT_MS of flight time it sends each PARAM_SET in
turn, waiting for that parameter's PARAM_VALUE (at most ANSWER_S) before the next, as MAVSDK
and QGroundControl do. It stops SECONDS after starting, or shortly after a STATUSTEXT says the
flight ended, and prints one JSON line: the PARAM_VALUE answers (name, value, flight time [ms]
when sent) and every STATUSTEXT.
"""

import json
import socket
import sys
import time

from pymavlink.dialects.v20 import common as mav

ENDS = ("completed at", "aborted at", "diverged at", "interrupted at")
LINGER_S = 0.3
ANSWER_S = 3.0


def main() -> None:
    seconds, at_ms = float(sys.argv[1]), int(sys.argv[2])
    changes = [(name, float(value)) for name, value in (a.split("=") for a in sys.argv[3:])]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.02)
    link = mav.MAVLink(None, 255, mav.MAV_COMP_ID_MISSIONPLANNER)
    link.robust_parsing = True
    print(f"listening on 127.0.0.1:{sock.getsockname()[1]}", flush=True)
    seen = {"answers": [], "statustexts": [], "sent": []}
    vehicle, flight_ms, stop_at = None, -1, time.monotonic() + seconds
    waiting: tuple[str, float] | None = None  # (name, give up at)
    while time.monotonic() < stop_at:
        try:
            data, sender = sock.recvfrom(4096)
        except TimeoutError:
            data, sender = b"", vehicle
        if vehicle is None and data:
            heartbeat = mav.MAVLink_heartbeat_message(
                mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3
            )
            sock.sendto(heartbeat.pack(link), sender)
        vehicle = sender
        for msg in link.parse_buffer(data) or []:
            kind = msg.get_type()
            if kind == "ATTITUDE":
                flight_ms = max(flight_ms, msg.time_boot_ms)
            elif kind == "STATUSTEXT":
                seen["statustexts"].append(msg.text)
                if msg.text.startswith(ENDS):
                    stop_at = min(stop_at, time.monotonic() + LINGER_S)
            elif kind == "PARAM_VALUE" and waiting and msg.param_id == waiting[0]:
                seen["answers"].append([msg.param_id, msg.param_value])
                waiting = None
        if waiting is not None and time.monotonic() > waiting[1]:
            seen["answers"].append([waiting[0], None])
            waiting = None
        if waiting is None and changes and flight_ms >= at_ms and vehicle is not None:
            name, value = changes.pop(0)
            set_message = mav.MAVLink_param_set_message(
                1, 1, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32
            )
            sock.sendto(set_message.pack(link), vehicle)
            seen["sent"].append([name, value, flight_ms])
            waiting = (name, time.monotonic() + ANSWER_S)
    print(json.dumps(seen), flush=True)


if __name__ == "__main__":
    main()
