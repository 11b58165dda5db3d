"""A third process for the loop-in tests: floods or forges packets at both sides of a flight.

    python intruder.py flood HOST:PORT [HOST:PORT ...]   random bytes and truncated packets
    python intruder.py random HOST:PORT [...]            random datagrams of up to MTU size
    python intruder.py rogue HOST:PORT [HOST:PORT ...]   forged HIL_ACTUATOR_CONTROLS / ODOMETRY
    python intruder.py heartbeats HOST:PORT [...]        valid HEARTBEATs as system 255, like a
                                                         ground station (MAVProxy) attached
    python intruder.py future HOST:PORT [...]            valid ODOMETRY with time_usec = 10**12
    python intruder.py flood --rate 15000 HOST:PORT      the same at another rate [datagrams/s]

Prints one line when it starts sending, then runs until killed: RATE_PER_S datagrams per
target per second (or --rate), sent in bursts every BURST_PERIOD_S, seeded so runs repeat. On
SIGTERM it prints `sent N in T s` (every target counted) and exits.
"""

import random
import signal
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
BURST_PERIOD_S = 0.001
MAX_RANDOM_BYTES = 1400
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


def random_datagrams(rng: random.Random) -> list[bytes]:
    """Random bytes, 1 to MAX_RANDOM_BYTES a datagram (what a parser pays most for)."""
    return [rng.randbytes(rng.randrange(1, MAX_RANDOM_BYTES + 1)) for _ in range(500)]


def rogue_packets() -> list[bytes]:
    """Well-formed forgeries from the right system ids, unsigned and signed with a wrong key:
    answers, states, and the controller's HEARTBEAT (which passes the simulator's screen)."""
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
            if k % 10 == 0:
                packets.append(ctl.encode(housekeeping.heartbeat_message(codec.CONTROLLER)))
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
    "random": lambda: random_datagrams(random.Random(8)),
    "rogue": rogue_packets,
    "heartbeats": heartbeat_packets,
    "future": future_packets,
}


def main() -> None:
    args = sys.argv[1:]
    mode = args.pop(0)
    rate_per_s = RATE_PER_S
    if args[0] == "--rate":
        rate_per_s = float(args[1])
        args = args[2:]
    targets = [parse_address(a) for a in args]
    packets = MODES[mode]()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stopping = []
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(True))
    i = sent = 0
    started = next_s = time.monotonic()
    print("intruding", flush=True)
    while not stopping:
        due = int((time.monotonic() - started) * rate_per_s)  # datagrams per target so far
        for _ in range(max(due - i, 0)):
            for target in targets:
                try:
                    sock.sendto(packets[i % len(packets)], target)
                    sent += 1
                except OSError:
                    pass
            i += 1
        next_s += BURST_PERIOD_S
        delay = next_s - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    print(f"sent {sent} in {time.monotonic() - started:.3f} s", flush=True)


if __name__ == "__main__":
    main()
