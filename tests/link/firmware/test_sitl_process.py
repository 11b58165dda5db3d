"""The SITL's process under the lockstep clock: it still quotes its arming-disable flags when
the bench asks (the CLI runs in the firmware's main loop, which the clock stops between packets;
SIGUSR1 lets it run on the real clock)."""

from __future__ import annotations

from quadcosim.link.firmware.lockstep_clock import clock_library
from quadcosim.link.firmware.motors import EscModel
from quadcosim.link.firmware.sitl_config import cli_script
from quadcosim.link.firmware.sitl_process import SitlProcess
from quadcosim.vehicle import VehicleParams


def test_a_stopped_lockstep_firmware_still_quotes_its_arming_flags(firmware, tmp_path) -> None:
    vehicle = VehicleParams()
    sitl = SitlProcess(firmware, tmp_path, preload=clock_library())
    try:
        sitl.start()
        sitl.configure(cli_script(vehicle, EscModel(vehicle.max_rotor_thrust_n)))
        # no state packet yet: the clock holds the main loop at its first motor packet
        flags = sitl.arming_flags()
    finally:
        sitl.close()
    assert flags.startswith("Arming disable flags:"), flags
