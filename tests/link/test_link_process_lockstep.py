"""Lockstep over real UDP with a real controller process: equality, tlog, errors, intruders."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil

from quadcosim.link.relay.impairment import Impairment
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.link.wire import codec, step_codec
from quadcosim.link.wire.udp import format_address
from quadcosim.registry import OFFSET_FREE_CONTROLLER_NAMES
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.flight.metrics import rmse_composite_m
from quadcosim.scenarios.flight.simulate import FlightAborted, simulate
from quadcosim.scenarios.flight.transports import TransportOptions, make_transport
from quadcosim.scenarios.spec.scenario import load_scenario
from quadcosim.threads import THREAD_VARIABLES

CONTROLLER = "parallel"
DURATION_S = 1.5
INTRUDER = Path(__file__).with_name("intruder.py")


def _scenario():
    return load_scenario("figure8").with_duration(DURATION_S)


def _fly(kind="lockstep", progress=None, controller=CONTROLLER, **options):
    scenario = _scenario()
    transport = make_transport(
        kind, controller, controller_config(scenario), TransportOptions(**options)
    )
    record = simulate(scenario, transport, progress=progress)
    return record, transport


def _rmse(record):
    return rmse_composite_m(record.position_m - record.reference_m)


class _Intruder:
    """Starts tests/link/intruder.py against both sides once the flight is under way."""

    def __init__(self, mode):
        self.mode, self.transport, self.process = mode, None, None

    def __call__(self, step, steps):
        if self.process is None and step == 1:
            targets = [
                format_address(self.transport.link.address),
                format_address(self.transport.link.peer),
            ]
            self.process = subprocess.Popen(
                [sys.executable, str(INTRUDER), self.mode, *targets],
                stdout=subprocess.PIPE,
                text=True,
            )
            assert self.process.stdout.readline().strip() == "intruding"  # then fly on

    def stop(self):
        if self.process is not None:
            self.process.kill()
            self.process.wait()
            self.process.stdout.close()


def _fly_with_intruder(mode, **options):
    scenario = _scenario()
    transport = make_transport(
        "lockstep", CONTROLLER, controller_config(scenario), TransportOptions(**options)
    )
    intruder = _Intruder(mode)
    intruder.transport = transport
    try:
        record = simulate(scenario, transport, progress=intruder)
    finally:
        intruder.stop()
    assert intruder.process is not None
    return record, transport


@pytest.fixture(scope="module")
def clean_run(tmp_path_factory):
    """One lockstep flight, its controller spawned without the BLAS thread variables the test
    suite sets for itself (tests/conftest.py): its one BLAS thread is the CLI's doing."""
    tlog = tmp_path_factory.mktemp("lockstep") / "run.tlog"
    with pytest.MonkeyPatch.context() as patch:
        for name in THREAD_VARIABLES:
            patch.delenv(name, raising=False)
        record, transport = _fly(tlog_path=tlog)
    return record, transport, tlog


def test_lockstep_equals_inproc_and_repeats_exactly(clean_run):
    record, transport, _ = clean_run
    inproc, _ = _fly("inproc")
    assert record.status == "completed" and record.completed_steps == inproc.completed_steps
    assert abs(_rmse(record) - _rmse(inproc)) < 1e-4
    assert np.max(np.abs(record.position_m - inproc.position_m)) < 1e-4
    again, _ = _fly()
    np.testing.assert_array_equal(again.position_m, record.position_m)
    np.testing.assert_array_equal(again.rotor_thrusts_n, record.rotor_thrusts_n)
    report = transport.report()
    assert report["answered_steps"] == record.completed_steps and report["packets"]["lost"] == 0
    # the controller's internals reached the record through DEBUG_FLOAT_ARRAY
    np.testing.assert_allclose(record.alpha, inproc.alpha, atol=1e-4)
    np.testing.assert_array_equal(record.mpc_triggered, inproc.mpc_triggered)
    assert np.all(record.controller_ms > 0.0)


def test_the_python_codec_flies_the_compiled_codecs_flight_bit_for_bit(clean_run, monkeypatch):
    """Both sides with the Python codec (QUADCOSIM_LINK_CODEC=python, which the spawned
    controller inherits) against the clean run, whose both sides ran the compiled one."""
    record, _, _ = clean_run
    assert step_codec.load_library() is not None  # the clean run's codec was the C
    monkeypatch.setenv(step_codec.CODEC_ENV_VAR, step_codec.PYTHON_CODEC)
    step_codec.load_library.cache_clear()
    try:
        python, _ = _fly()
    finally:
        monkeypatch.delenv(step_codec.CODEC_ENV_VAR)
        step_codec.load_library.cache_clear()
    assert python.completed_steps == record.completed_steps
    for name in (
        "position_m",
        "rotor_thrusts_n",
        "thrust_torque",
        "alpha",
        "mpc_triggered",
        "gains",
    ):
        np.testing.assert_array_equal(getattr(python, name), getattr(record, name), err_msg=name)


@pytest.mark.parametrize("controller", OFFSET_FREE_CONTROLLER_NAMES)
def test_the_offset_free_controllers_fly_over_lockstep_as_in_process(controller):
    """Their controller process names its kind in HEARTBEAT (custom_mode 5..7; it died at the
    first one when only the paper's four had a mode) and flies as in-process, within the
    float32 wire bound of the test above."""
    record, transport = _fly(controller=controller)
    inproc, _ = _fly("inproc", controller=controller)
    assert record.status == "completed" and record.completed_steps == inproc.completed_steps
    assert np.max(np.abs(record.position_m - inproc.position_m)) < 1e-4
    assert transport.report()["answered_steps"] == record.completed_steps


def test_tlog_holds_every_step_read_back_with_pymavlink(clean_run):
    record, _, tlog = clean_run
    log = mavutil.mavlink_connection(str(tlog))
    seen = {"ODOMETRY": set(), "HIL_ACTUATOR_CONTROLS": set(), "DEBUG_FLOAT_ARRAY": set()}
    while (msg := log.recv_match(type=list(seen))) is not None:
        seen[msg.get_type()].add(msg.time_usec)
    log.close()
    steps = {codec.seconds_to_us(t) for t in record.time_s}
    for name, times in seen.items():
        assert steps <= times, name


def test_flood_from_a_third_process_changes_nothing(clean_run):
    reference, _, _ = clean_run
    record, transport = _fly_with_intruder("flood")
    np.testing.assert_array_equal(record.position_m, reference.position_m)
    report = transport.report()
    # the flood comes from another address: the simulator screens it before decoding it
    screen = report["screen_counters"]
    assert screen["bad_header"] > 0
    assert screen["strangers"] == screen["bad_header"] + screen["over_budget"] + screen["admitted"]
    controller = report["controller_process"]
    assert controller["returncode"] == 0  # it was alive until close() stopped it
    # a spawned controller talks to one fixed address: the flood is dropped by its socket
    assert controller["summary"]["udp"]["foreign_address"] > 0


LOSS = 0.1
"""Of every datagram through the relay: about 17 of a 1.5 s parallel flight's 171 setpoint rows
are dropped (none: probability e^-17), each costing one answer timeout."""
LOSSY_TIMING = LinkTiming(answer_timeout_s=0.02, max_resends=250)
"""A short answer timeout, so ~80 drops cost ~2 s; resends enough for a 5 s stall of a busy
machine (a spurious resend changes nothing: it is answered from the controller's cache)."""


def test_a_lossy_link_changes_nothing_in_lockstep(clean_run):
    """A setpoint row lost on the way is not filled in from its neighbour (as a real-time
    controller does): the step is not answered until the simulator's resend brings the window
    again, so the flight is the clean one bit for bit (before, a lost row changed it by ~1e-6)."""
    reference, _, _ = clean_run
    record, transport = _fly(
        impairment=Impairment(loss=LOSS), impairment_seed=5, timing=LOSSY_TIMING
    )
    report = transport.report()
    assert record.status == "completed", record.message
    np.testing.assert_array_equal(record.position_m, reference.position_m)
    np.testing.assert_array_equal(record.rotor_thrusts_n, reference.rotor_thrusts_n)
    setpoints = report["controller_process"]["summary"]["setpoints"]
    assert setpoints["previews_incomplete"] > 0 and setpoints["rows_filled"] == 0, setpoints


def test_signing_rejects_a_rogue_and_changes_nothing(clean_run, tmp_path):
    reference, _, _ = clean_run
    key = tmp_path / "link.key"
    key.write_bytes(bytes(range(32)))
    record, transport = _fly_with_intruder("rogue", signing_key=key)
    np.testing.assert_array_equal(record.position_m, reference.position_m)
    report = transport.report()
    sim = report["link_counters"]
    # the forged HEARTBEATs pass the simulator's screen and fail their signature; the forged
    # answers and states are dropped by the screen unparsed (they come from another address)
    assert sim["unsigned_rejected"] > 0 and sim["bad_signature"] > 0
    assert report["screen_counters"]["bad_header"] > 0
    assert report["unexpected_answers"] == 0
    assert report["controller_process"]["summary"]["udp"]["foreign_address"] > 0


def test_killed_controller_ends_with_an_error_naming_the_step():
    transport_box = []

    def kill_at_30(step, steps):
        if step == 30:
            transport_box[0].child.process.kill()

    scenario = _scenario()
    timing = LinkTiming(answer_timeout_s=0.05, max_resends=3)
    transport = make_transport(
        "lockstep", CONTROLLER, controller_config(scenario), TransportOptions(timing=timing)
    )
    transport_box.append(transport)
    with pytest.raises(FlightAborted, match=r"step 30 \(t = 0\.300 s\)") as aborted:
        simulate(scenario, transport, progress=kill_at_30)
    assert aborted.value.record.completed_steps == 30
    assert "exited" in str(aborted.value)
    assert [e.kind for e in transport.stats.events].count("failsafe") == 1
    # exactly max_resends for the step whose controller died (a loaded machine may add resends
    # at earlier steps: those answers were late, not lost)
    resends = [e for e in transport.stats.events if e.kind == "resend" and e.step == 30]
    assert len(resends) == 3


def test_controller_restarted_mid_flight_resumes(restart_controller):
    scenario = _scenario()
    timing = LinkTiming(answer_timeout_s=0.1, max_resends=100)
    transport = make_transport(
        "lockstep", CONTROLLER, controller_config(scenario), TransportOptions(timing=timing)
    )

    def restart_at_40(step, steps):
        if step == 40:
            restart_controller(transport, "--lockstep")

    record = simulate(scenario, transport, progress=restart_at_40)
    assert record.status == "completed"
    peers = [e for e in transport.stats.events if e.kind == "peer"]
    assert len(peers) == 2 and "was" in peers[1].message and peers[1].step == 40
    assert transport.stats.resends >= 1
    assert np.max(np.abs(record.position_m - record.reference_m)) < 0.5


def test_the_spawned_controller_runs_one_blas_thread(clean_run):
    """The CLI limits BLAS before numpy loads; the spawned controller inherits it."""
    _, transport, _ = clean_run
    summary = transport.report()["controller_process"]["summary"]
    assert summary["blas_threads"] and set(summary["blas_threads"].values()) == {1}
