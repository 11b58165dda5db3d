"""MAVSDK (the `mavsdk` wheel and its C++ core) as a real client of `quadcosim run --gcs`: a
script waits for in-air and reads what its telemetry, param and mission plugins give during a
real-time flight; the values are checked against the flight's trajectory.csv and scenario.

One flight for the whole file (a module fixture): 4 s of figure-8 in real time, started once
MAVSDK has spoken (--gcs-wait-s), with the origin moved by --home; MAVSDK sets PID_KP to 6
during it.
"""

import json
import math
from pathlib import Path

import numpy as np
import pymap3d
import pytest
from client_flight import fly_with_client

from quadcosim.link.ground_station.geodetic import Geodetic
from quadcosim.link.ground_station.mission import reference_waypoints
from quadcosim.link.ground_station.vehicle_messages import BATTERY_CELL_MV, BATTERY_CELLS
from quadcosim.link.wire.parameters import vehicle_parameters
from quadcosim.link.wire.udp import UdpSocket
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.spec.scenario import load_scenario

pytestmark = pytest.mark.realtime
CLIENT = Path(__file__).with_name("mavsdk_station.py")
HOME = (-33.8568, 151.2153, 20.0)
DURATION_S = 4.0
WAIT_S = 60.0
TELEMETRY = (
    "position",
    "home",
    "gps",
    "in_air",
    "landed_state",
    "flight_mode",
    "battery",
    "health",
    "attitude",
    "velocity_ned",
)


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """(what MAVSDK saw, trajectory.csv as an array by column, the out folder)."""
    with UdpSocket(("127.0.0.1", 0)) as probe:  # a free port for MAVSDK to listen on
        port = probe.address[1]
    out = tmp_path_factory.mktemp("mavsdk") / "run"
    flags = "run --scenario figure8 --controller pid --transport realtime --no-plots"
    run = [*flags.split(), "--duration", str(DURATION_S), f"--home={','.join(map(str, HOME))}"]
    seen, columns, _ = fly_with_client([str(CLIENT), str(port), str(WAIT_S)], run, out, WAIT_S)
    return seen, columns, out


def _samples(seen):
    """MAVSDK's samples of the flown states: the stream's last state, at t = DURATION_S, is the
    state after the last step, which trajectory.csv (the state at each step's start) does not
    hold; on a busy machine MAVSDK may still read it, with the mode already HOLD, before it
    reports landed."""
    assert seen["connected"] and seen["in_air"], seen
    flown = [s for s in seen["samples"] if s["attitude"][0] < round(DURATION_S * 1e6)]
    assert len(flown) >= 10  # 50 ms apart over the 4 s flight, minus the plugins' time
    return flown


def test_mavsdk_sees_ten_of_ten_telemetry_items(session):
    seen, _, _ = session
    samples = _samples(seen)
    got = {
        "position": all(not math.isnan(s["position"][0]) for s in samples),
        "home": all(not math.isnan(s["home"][0]) for s in samples),
        "gps": all(s["gps"] == [3, 12] for s in samples),  # 3-D fix, 12 satellites
        "in_air": seen["in_air"] and seen["landed_after"] == "ON_GROUND",
        "landed_state": all(s["landed_state"] == "IN_AIR" for s in samples),
        "flight_mode": all(s["flight_mode"] == "OFFBOARD" for s in samples)
        and seen["mode_after"] == "HOLD",
        "battery": all(
            math.isclose(s["battery"][0], BATTERY_CELLS * BATTERY_CELL_MV / 1000, abs_tol=1e-3)
            for s in samples
        ),
        "health": all(all(s["health"].values()) and s["health_all_ok"] for s in samples),
        "attitude": all(not math.isnan(s["attitude"][1]) for s in samples),
        "velocity_ned": all(not math.isnan(s["velocity_ned"][0]) for s in samples),
    }
    assert [name for name in TELEMETRY if not got[name]] == [], samples[len(samples) // 2]
    assert seen["autopilot"] == 1  # MAVSDK's Autopilot.PX4
    home = samples[-1]["home"]
    assert abs(home[0] - HOME[0]) <= 1e-7 and abs(home[1] - HOME[1]) <= 1e-7  # degE7 on the wire
    assert abs(home[2] - HOME[2]) <= 1e-3  # mm


def _quantisation_m():
    """How far a GLOBAL_POSITION_INT point may lie from the state it encodes [m]: half a degE7
    in latitude and longitude, half a millimetre in height, at HOME."""
    east, north, _ = pymap3d.geodetic2enu(HOME[0] + 0.5e-7, HOME[1] + 0.5e-7, HOME[2], *HOME)
    return math.sqrt(east**2 + north**2 + 0.0005**2)


def _nearest_m(points, path):
    return np.array([np.min(np.linalg.norm(path - p, axis=1)) for p in points])


def test_mavsdk_positions_are_states_of_the_flight(session):
    """Each position MAVSDK read, taken back to the local frame by pymap3d, is one of the flown
    states (trajectory.csv) to within the wire's quantisation; a swap of east and north (a real
    frame mistake) is caught."""
    seen, columns, _ = session
    enu = np.array(
        [
            pymap3d.geodetic2enu(lat, lon, alt, *HOME)
            for lat, lon, alt, _ in (s["position"] for s in _samples(seen))
        ]
    )
    path = np.column_stack([columns["x_m"], columns["y_m"], columns["z_m"]])
    bound = _quantisation_m() + 1e-4  # + float32 of MAVSDK's absolute altitude near 20 m
    assert np.max(_nearest_m(enu, path)) <= bound
    relative = np.array([s["position"][3] for s in _samples(seen)])
    assert np.allclose(relative, enu[:, 2], atol=2e-3)  # height above home, mm on the wire
    assert np.max(_nearest_m(enu[:, [1, 0, 2]], path)) > 100 * bound  # negative control


def test_mavsdk_attitude_and_velocity_match_the_flight(session):
    seen, columns, _ = session
    samples = _samples(seen)
    period_ms = 1000 * (columns["time_s"][1] - columns["time_s"][0])
    for s in samples:
        time_us, roll, pitch, yaw = s["attitude"]
        k = round(time_us / 1000 / period_ms)  # the state after step k - 1: row k
        phi, theta, psi = (math.degrees(columns[c][k]) for c in ("phi_rad", "theta_rad", "psi_rad"))
        assert abs(roll - phi) < 1e-4 and abs(pitch + theta) < 1e-4  # float32 rad on the wire
        assert abs(math.remainder(yaw - (90.0 - psi), 360.0)) < 1e-4
    velocities = np.column_stack([columns["vy_m_s"], columns["vx_m_s"], -columns["vz_m_s"]])
    ned = np.array([s["velocity_ned"] for s in samples])
    assert np.max(_nearest_m(ned, velocities)) <= math.sqrt(3) * 0.005 + 1e-6  # cm/s on the wire


def test_mavsdk_reads_the_parameters_and_the_mission(session):
    seen, _, _ = session
    scenario = load_scenario("figure8").with_duration(DURATION_S).with_home(HOME)
    config = controller_config(scenario, None)
    expected = {p.name: float(np.float32(p.value)) for p in vehicle_parameters(config, scenario)}
    assert seen["params"] == expected  # read before the gain was changed
    waypoints = reference_waypoints(scenario.trajectory, DURATION_S, Geodetic(*HOME))
    assert [(seq, x, y) for seq, _, _, x, y, _ in seen["mission"]] == [
        (i, round(p.lat_deg * 1e7), round(p.lon_deg * 1e7)) for i, p in enumerate(waypoints)
    ]
    heights = np.array([z for *_, z in seen["mission"]])
    assert np.allclose(heights, [p.alt_m - HOME[2] for p in waypoints], atol=1e-5)


def test_a_gain_set_by_mavsdk_changes_the_realtime_flight(session):
    """PARAM_SET PID_KP = 6 reaches the controller within the flight: MAVSDK's set succeeds
    (its PARAM_VALUE echo says 6), result.json records a `gain` event with time and old/new,
    and trajectory.csv's Kp jumps by 1.5 at that step, give or take what the fuzzy adaptation
    moves it in one step (its largest step elsewhere, a third of the jump at most)."""
    seen, columns, out = session
    assert seen["gain_set"] == "ok" and seen["kp_after"] == 6.0, seen.get("gain_set")
    events = json.loads((out / "result.json").read_text())["events"]
    (gain,) = [e for e in events if e["kind"] == "gain"]
    assert gain["message"] == "PID_KP 4.5 -> 6" and 0.0 < gain["t_s"] < DURATION_S
    kp = columns["kp_1_s2"]
    steps = np.diff(kp)
    k = int(np.argmax(steps))
    others = np.delete(np.abs(steps), k)
    assert abs(steps[k] - 1.5) <= others.max() < steps[k] / 2
    assert abs(columns["time_s"][k] - gain["t_s"]) < 0.5  # the change at the event, not later
