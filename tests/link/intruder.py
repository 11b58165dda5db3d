"""A third process for the loop-in tests: floods or forges packets at both sides of a flight.

    python intruder.py flood HOST:PORT [HOST:PORT ...]   random bytes and truncated packets
    python intruder.py rogue HOST:PORT [HOST:PORT ...]   forged HIL_ACTUATOR_CONTROLS / ODOMETRY
    python intruder.py heartbeats HOST:PORT [...]        valid HEARTBEATs as system 255, like a
                                                         ground station (MAVProxy) attached
    python intruder.py future HOST:PORT [...]            valid ODOMETRY with time_usec = 10**12

Prints one line when it starts sending, then runs until killed: RATE_PER_S datagrams per
target per second, seeded so runs repeat.
"""

import random
import socket
import sys
import time

import numpy as np
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import VehicleState
from quadcosim.link.wire import codec, housekeeping
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.signing import SigningConfig
from quadcosim.link.wire.udp import parse_address

RATE_PER_S = 2000
WRONG_KEY = bytes(range(100, 132))


def flood_packets(rng: random.Random) -> list[bytes]:
    """Junk: random bytes, MAVLink-looking garbage, truncated and bit-flipped real packets."""
    sim = MavlinkEndpoint(codec.SIMULATOR)
    ctl = MavlinkEndpoint(codec.CONTROLLER)
    odometry = sim.encode(codec.odometry_message(10_000, VehicleState.hover_at(np.ones(3))))
    actuator = ctl.encode(
        codec.actuator_message(codec.ActuatorControls(10_000, np.full(4, 0.9), lockstep=True))
    )
    packets = []
    for _ in range(200):
        kind = rng.randrange(4)
        if kind == 0:
            packets.append(rng.randbytes(rng.randrange(1, 300)))
        elif kind == 1:
            packets.append(b"\xfd" + rng.randbytes(rng.randrange(1, 60)))
        elif kind == 2:
            real = rng.choice([odometry, actuator])
            packets.append(real[: rng.randrange(1, len(real))])
        else:
            real = bytearray(rng.choice([odometry, actuator]))
            real[rng.randrange(10, len(real))] ^= 0xFF
            packets.append(bytes(real))
    return packets


def rogue_packets() -> list[bytes]:
    """Well-formed forgeries from the right system ids: unsigned, and signed with a wrong key."""
    packets = []
    senders = [
        (
            MavlinkEndpoint(codec.CONTROLLER, signing=signing),
            MavlinkEndpoint(codec.SIMULATOR, signing=signing),
        )
        for signing in (None, SigningConfig(WRONG_KEY))
    ]
    for k in range(400):
        time_us = k * 10_000
        for ctl, sim in senders:  # unsigned and wrongly signed, interleaved
            packets.append(
                ctl.encode(
                    codec.actuator_message(
                        codec.ActuatorControls(
                            time_us, np.array([1.0, 0.0, 1.0, 0.0]), lockstep=True
                        )
                    )
                )
            )
            packets.append(
                sim.encode(
                    codec.odometry_message(
                        time_us, VehicleState.hover_at(np.array([5.0, 5.0, -3.0]))
                    )
                )
            )
    return packets


def heartbeat_packets() -> list[bytes]:
    """A ground station's HEARTBEATs (system 255, as MAVProxy and QGroundControl use)."""
    gcs = MavlinkEndpoint(codec.Identity(255, 190, mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID))
    return [gcs.encode(housekeeping.heartbeat_message(gcs.identity)) for _ in range(256)]


def future_packets() -> list[bytes]:
    """A valid ODOMETRY from the simulator's system id, 11.6 days into the flight."""
    sim = MavlinkEndpoint(codec.SIMULATOR)
    state = VehicleState.hover_at(np.array([5.0, 5.0, -3.0]))
    return [sim.encode(codec.odometry_message(10**12, state))]


MODES = {
    "flood": lambda: flood_packets(random.Random(7)),
    "rogue": rogue_packets,
    "heartbeats": heartbeat_packets,
    "future": future_packets,
}


def main() -> None:
    mode, targets = sys.argv[1], [parse_address(a) for a in sys.argv[2:]]
    packets = MODES[mode]()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    period_s = 1.0 / RATE_PER_S
    i = 0
    next_s = time.monotonic()
    print("intruding", flush=True)
    while True:
        for target in targets:
            try:
                sock.sendto(packets[i % len(packets)], target)
            except OSError:
                pass
        i += 1
        next_s += period_s
        delay = next_s - time.monotonic()
        if delay > 0:
            time.sleep(delay)


if __name__ == "__main__":
    main()
