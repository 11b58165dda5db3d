"""Gains changed by a ground station during real-time flights: a pymavlink ground station process
(gain_station.py) sets them over UDP on the --gcs port; the simulator forwards each to the
controller process on the control link; the controller answers. Each kind of change shows in
the flight that follows it (trajectory.csv), each is a `gain` event in result.json, and what
cannot change in flight is refused with a STATUSTEXT saying why and the value unchanged.

Four 4 s figure-8 flights (pid, parallel, mpc on OSQP, mpc-of on DAQP), the changes sent 1.5 s
into each.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from client_flight import fly_with_client

from quadcosim.controller.config import ControllerConfig

pytestmark = pytest.mark.realtime
CLIENT = Path(__file__).with_name("gain_station.py")
DURATION_S = 4.0
AT_MS = 1500
WAIT_S = 60.0
SETTLE_S = 0.3
"""After a change, the flight's response to it is judged from this much later on."""
CHANGES = {
    "pid": ["ATT_WN_3=50", "PID_I_LIM=2", "MPC_NP=5", "SIM_SEED=3", "ET_DELTA=1"],
    "parallel": ["ET_DELTA=100", "ET_SIGMA=0"],
    "mpc": ["MPC_R_DU_1=10000", "OF_TAU=0.5"],
    "mpc-of": ["OF_TAU=0.5", "MPC_R_DU_1=10000"],  # on DAQP
}
DAQP_FIGURE8 = (Path(__file__).parents[2] / "scenarios" / "figure8.toml").read_text() + (
    '\n[mpc]\nsolver = "daqp"\n'
)


def _fly(controller, out, scenario="figure8"):
    flags = f"run --scenario {scenario} --controller {controller} --transport realtime"
    run = [*flags.split(), "--no-plots", "--duration", str(DURATION_S)]
    client = [str(CLIENT), str(WAIT_S), str(AT_MS), *CHANGES[controller]]
    seen, columns, events = fly_with_client(client, run, out, WAIT_S)
    gains = {e["message"].split()[0]: e for e in events if e["kind"] == "gain"}
    latency = json.loads((out / "link.json").read_text())["state_to_actuator_latency_ms"]
    text = "".join(seen["statustexts"])
    return {"seen": seen, "columns": columns, "gains": gains, "text": text, "latency": latency}


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    root = tmp_path_factory.mktemp("gains")
    daqp = root / "figure8-daqp.toml"
    daqp.write_text(DAQP_FIGURE8)
    scenarios = {"mpc-of": str(daqp)}
    return {
        controller: _fly(controller, root / controller, scenarios.get(controller, "figure8"))
        for controller in CHANGES
    }


def _after(flight, name):
    """Rows from SETTLE_S after the change of `name` on, and the rows before it (from 0.5 s,
    past the start's transient)."""
    t, t_change = flight["columns"]["time_s"], flight["gains"][name]["t_s"]
    return t >= t_change + SETTLE_S, (t > 0.5) & (t < t_change)


def test_each_change_is_answered_and_recorded_with_time_and_old_and_new(flights):
    pid = flights["pid"]
    assert pid["seen"]["answers"] == [
        ["ATT_WN_3", 50.0],
        ["PID_I_LIM", 2.0],
        ["MPC_NP", 20.0],  # refused: unchanged
        ["SIM_SEED", 0.0],
        ["ET_DELTA", np.float32(ControllerConfig().trigger.delta_m)],
    ]
    assert set(pid["gains"]) == {"ATT_WN_3", "PID_I_LIM"}  # refusals are not changes
    assert pid["gains"]["ATT_WN_3"]["message"] == "ATT_WN_3 10 -> 50"
    assert pid["gains"]["PID_I_LIM"]["message"] == "PID_I_LIM 4 -> 2"
    for flight in flights.values():
        for event in flight["gains"].values():
            assert AT_MS / 1000 <= event["t_s"] < DURATION_S
    assert flights["parallel"]["gains"]["ET_SIGMA"]["message"] == "ET_SIGMA 0.15 -> 0"
    assert flights["mpc"]["gains"]["MPC_R_DU_1"]["message"] == "MPC_R_DU_1 0.1 -> 10000"
    assert flights["mpc-of"]["seen"]["answers"] == [["OF_TAU", 0.5], ["MPC_R_DU_1", 10000.0]]
    assert flights["mpc-of"]["gains"]["OF_TAU"]["message"] == "OF_TAU 0.05 -> 0.5"


def test_what_cannot_change_in_flight_is_refused_saying_why(flights):
    pid, mpc = flights["pid"]["text"], flights["mpc"]["text"]
    assert "PARAM_SET MPC_NP refused: the prediction horizon sets the QP's size" in pid
    assert "PARAM_SET SIM_SEED refused: a scenario value, fixed for the flight" in pid
    assert "PARAM_SET ET_DELTA refused: pid has no event trigger" in pid
    assert "PARAM_SET OF_TAU refused: mpc has no disturbance observer" in mpc
    assert flights["mpc"]["seen"]["answers"][1] == ["OF_TAU", np.float32(0.05)]


def delay_tolerance_s(wn_rad_s: float, zeta: float) -> float:
    """The loop delay [s] a PD attitude loop (kp = wn^2, kd = 2 zeta wn on a double integrator)
    tolerates before it goes unstable: its phase margin over its crossover frequency."""
    crossover_sq = (4 * zeta**2 + math.sqrt(16 * zeta**4 + 4)) / 2  # (w_c / wn)^2: |L| = 1
    phase_margin_rad = math.atan(2 * zeta * math.sqrt(crossover_sq))
    return phase_margin_rad / (wn_rad_s * math.sqrt(crossover_sq))


def test_the_attitude_gain_stiffens_the_yaw_loop(flights):
    """ATT_WN_3 10 -> 50 rad/s (kp 25 times): the yaw error the figure-8 excites falls by more
    than 10 times after the change; before it, it did not (the flight's own negative control).
    Judged on the median: on a slow machine a late answer adds a spike (seen on the emulated
    reference machine: 1.0e-3 rad after the change, where the errors were ~1e-6), which the
    largest error would count and the gain has nothing to do with.

    That holds while the loop keeps at least half its phase margin: then it is still damped
    (zeta ~0.35) and the error falls ~25 / 1.5 times. The 50 rad/s loop tolerates 13.7 ms of
    delay (delay_tolerance_s); quiet, a real-time answer takes 0.6 ms at the median, plus half
    a period's hold. A machine that cannot keep real time (the emulated reference machine's
    CPU quota: answers 10 ms late at the median, 31 ms at p95) makes the stiffer loop
    oscillate, as it would a real vehicle: there the flight must still complete (asserted by
    _fly) with the yaw bounded, and the test says which case it judged."""
    flight = flights["pid"]
    after, before = _after(flight, "ATT_WN_3")
    psi = np.abs(flight["columns"]["psi_rad"])
    zeta = ControllerConfig().attitude.damping_ratio[2]
    delay_s = flight["latency"]["p50"] / 1000 + 0.5 * ControllerConfig().control_period_s
    if delay_s <= 0.5 * delay_tolerance_s(50.0, zeta):
        assert np.median(psi[after]) < 0.1 * np.median(psi[before]), delay_s
    else:
        print(f"answers {delay_s * 1e3:.1f} ms late: the 50 rad/s loop's margin is spent")
        assert psi[after].max() < 0.2, delay_s  # bounded (0.05 rad there; before, 0.005 rad)


def test_a_late_loop_loses_its_margin():
    """delay_tolerance_s against the loop's own numbers: its phase margin is spent at that delay
    (|L| = 1 and the phase at -pi there), and a stiffer loop tolerates less."""
    wn, zeta = 50.0, 0.9
    delay_s = delay_tolerance_s(wn, zeta)
    w = wn * math.sqrt((4 * zeta**2 + math.sqrt(16 * zeta**4 + 4)) / 2)
    loop = (wn**2 + 2j * zeta * wn * w) / (1j * w) ** 2 * np.exp(-1j * w * delay_s)
    assert abs(abs(loop) - 1) < 1e-12 and abs(abs(np.angle(loop)) - math.pi) < 1e-9
    assert delay_tolerance_s(10.0, zeta) == pytest.approx(5 * delay_s)
    assert 0.0136 < delay_s < 0.0138


def test_the_trigger_threshold_leaves_only_the_plan_s_end_to_trigger(flights):
    """ET_DELTA 100 m, ET_SIGMA 0: no tracking error reaches the threshold, so the MPC solves
    only when its stored plan is used up, once in Nc controller steps (in the rows, at most
    1.5 in Nc: a busy machine's late answers shift a solve's row by a step or two; states the
    controller skipped only lower the rate); before, the error triggered it far more often."""
    flight = flights["parallel"]
    after, before = _after(flight, "ET_SIGMA")
    triggered = flight["columns"]["mpc_triggered"] == 1.0
    nc = ControllerConfig().mpc.control_horizon_steps
    assert triggered[after].mean() <= 1.5 / nc
    assert triggered[before].mean() >= 3.0 / nc


@pytest.mark.parametrize("controller", ["mpc", "mpc-of"])
def test_an_mpc_weight_smooths_the_thrust(flights, controller):
    """MPC_R_DU_1 0.1 -> 10000 (the weight on thrust increments), on OSQP (mpc) and on DAQP
    (mpc-of): the largest step-to-step thrust change falls by more than 20 times; the same
    flight's steps before are the control."""
    flight = flights[controller]
    after, before = _after(flight, "MPC_R_DU_1")
    du = np.abs(np.diff(flight["columns"]["U1_n"], prepend=np.nan))
    assert du[after].max() < 0.05 * du[before].max()
