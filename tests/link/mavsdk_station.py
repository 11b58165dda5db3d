"""A MAVSDK script, the way people automate tests against an autopilot: waits for the vehicle
to be in the air, reads what MAVSDK's telemetry, param and mission plugins give, prints JSON.

    python mavsdk_station.py PORT SECONDS

Listens on udpin://127.0.0.1:PORT (prints `listening on 127.0.0.1:PORT`), where a flight's
--gcs stream sends. Waits up to SECONDS for an autopilot and for in_air; while in the air it
samples position, velocity_ned, attitude and the rest every 50 ms, reads every parameter,
downloads the mission, sets PID_KP to 6 (a gain changed in flight), and stops when the vehicle
is no longer in the air (or SECONDS pass).
"""

import json
import sys
import time

from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.mission_raw.mission_raw import MissionRaw
from mavsdk.plugins.param.param import Param
from mavsdk.plugins.telemetry.telemetry import Telemetry

SAMPLE_PERIOD_S = 0.05


def main() -> None:
    port, seconds = int(sys.argv[1]), float(sys.argv[2])
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    print(f"listening on 127.0.0.1:{port}", flush=True)
    stop_at = time.monotonic() + seconds
    system = mavsdk.first_autopilot(seconds)
    seen = {"connected": system is not None}
    if system is not None:
        seen.update(watch(system, stop_at))
    print(json.dumps(seen), flush=True)


def watch(system, stop_at: float) -> dict:
    telemetry = Telemetry(system)
    seen = {"autopilot": int(system.autopilot_type()), "in_air": False, "samples": []}
    while time.monotonic() < stop_at and not telemetry.in_air():
        time.sleep(SAMPLE_PERIOD_S)
    seen["in_air"] = telemetry.in_air()
    params_read = mission_read = gain_set = False
    while time.monotonic() < stop_at and telemetry.in_air():
        seen["samples"].append(sample(telemetry))
        if not params_read:
            params_read = True
            every = Param(system).get_all_params()
            seen["params"] = {p.name: p.value for p in every.float_params}
            seen["int_params"] = len(every.int_params)
        elif not mission_read:
            mission_read = True
            items = MissionRaw(system).download_mission()
            seen["mission"] = [[i.seq, i.frame, i.command, i.x, i.y, i.z] for i in items]
        elif not gain_set:
            gain_set = True
            try:
                Param(system).set_param_float("PID_KP", 6.0)
                seen["gain_set"] = "ok"
            except Exception as error:  # noqa: BLE001 - the test reads what MAVSDK said
                seen["gain_set"] = repr(error)
            seen["kp_after"] = Param(system).get_param_float("PID_KP")
        time.sleep(SAMPLE_PERIOD_S)
    seen["landed_after"] = str(telemetry.landed_state().name)
    seen["mode_after"] = str(telemetry.flight_mode().name)
    return seen


def sample(telemetry) -> dict:
    position, home, velocity = telemetry.position(), telemetry.home(), telemetry.velocity_ned()
    attitude, gps, battery = telemetry.attitude_euler(), telemetry.gps_info(), telemetry.battery()
    health = telemetry.health()
    return {
        "position": [
            position.latitude_deg,
            position.longitude_deg,
            position.absolute_altitude_m,
            position.relative_altitude_m,
        ],
        "home": [home.latitude_deg, home.longitude_deg, home.absolute_altitude_m],
        "velocity_ned": [velocity.north_m_s, velocity.east_m_s, velocity.down_m_s],
        "attitude": [
            attitude.timestamp_us,
            attitude.roll_deg,
            attitude.pitch_deg,
            attitude.yaw_deg,
        ],
        "gps": [int(gps.fix_type), gps.num_satellites],
        "battery": [battery.voltage_v, battery.remaining_percent],
        "flight_mode": str(telemetry.flight_mode().name),
        "landed_state": str(telemetry.landed_state().name),
        "armed": telemetry.armed(),
        "health": {k: v for k, v in vars(health).items() if k.startswith("is_")},
        "health_all_ok": telemetry.health_all_ok(),
    }


if __name__ == "__main__":
    main()
