"""The lockstep clock's library: compiled once into the cache, its compiler's errors named;
preloaded into a real SITL, it takes in one state packet per stop of the firmware's main loop,
however early the packet came."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from quadcosim.contract import VehicleState
from quadcosim.link.firmware import lockstep_clock
from quadcosim.link.firmware.imu import Imu
from quadcosim.link.firmware.lockstep_clock import clock_library
from quadcosim.link.firmware.motors import EscModel
from quadcosim.link.firmware.sitl_build import FirmwareBuildError
from quadcosim.link.firmware.sitl_config import FIRMWARE_PERIOD_S, RC_LOW_US, cli_script
from quadcosim.link.firmware.sitl_process import ANSWER_TIMEOUT_S, SitlProcess
from quadcosim.link.firmware.sitl_wire import pack_rc
from quadcosim.vehicle import VehicleParams

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc on PATH")


def test_it_compiles_into_the_cache_once(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("QUADCOSIM_CACHE_DIR", str(tmp_path))
    library = clock_library()
    assert library.is_file() and library.parent == tmp_path / "firmware"
    made_ns = library.stat().st_mtime_ns
    assert clock_library() == library
    assert library.stat().st_mtime_ns == made_ns  # the cached one, not compiled again


def test_a_source_that_does_not_compile_names_gcc_and_its_error(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("QUADCOSIM_CACHE_DIR", str(tmp_path))
    broken = tmp_path / "lockstep_clock.c"
    broken.write_text("int clock_gettime(void) { return undeclared; }\n", encoding="utf-8")
    monkeypatch.setattr(lockstep_clock, "clock_source", lambda: broken)
    with pytest.raises(FirmwareBuildError, match=r"did not compile \(`gcc (.|\n)*undeclared"):
        clock_library()
    assert not list((tmp_path / "firmware").glob("lockstep_clock-*.so"))


def test_a_cache_path_ld_preload_would_split_is_refused_naming_the_setting(
    monkeypatch, tmp_path
) -> None:
    monkeypatch.setenv("QUADCOSIM_CACHE_DIR", str(tmp_path / "my cache"))
    with pytest.raises(FirmwareBuildError, match="spaces and colons; point QUADCOSIM_CACHE_DIR"):
        clock_library()


AHEAD_PACKETS = 3
"""State packets (each with its RC packet) sent at once, as a bench ahead of the firmware
sends them: they reach the SITL while its main loop runs, or two in one stop."""


def test_packets_sent_at_once_are_taken_in_one_per_stop_each_answered(firmware, tmp_path):
    vehicle = VehicleParams()
    sitl = SitlProcess(firmware, tmp_path, preload=clock_library())
    imu = Imu(vehicle.gravity_m_s2, FIRMWARE_PERIOD_S)
    rest = VehicleState.hover_at(np.array([0.0, 0.0, 1.0]))
    try:
        sitl.start()
        sitl.configure(cli_script(vehicle, EscModel(vehicle.max_rotor_thrust_n)))
        sitl.drain()  # the configuring SITL's motor packet, if it sent one
        for packet in range(1, AHEAD_PACKETS + 1):
            stamp_s = packet * FIRMWARE_PERIOD_S
            sitl.send_rc(pack_rc(stamp_s, (1500, 1500, RC_LOW_US, 1500, RC_LOW_US)))
            sitl.send_state(imu.packet(stamp_s, rest).pack())
        answers = [sitl.receive(ANSWER_TIMEOUT_S) for _ in range(AHEAD_PACKETS)]
    finally:
        sitl.close()
    # two packets folded into one stop (the clock before: a packet's thread could take the
    # next packet in the stop it had just released) get one answer, and the next one none
    assert all(answer is not None for answer in answers), answers
