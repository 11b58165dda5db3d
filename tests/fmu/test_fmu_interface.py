"""The Quadrotor FMU's actuators (clamp, motor lag), instance independence and error reports."""

from __future__ import annotations

import math
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmu_helpers import constant_commands, fmi_function, run_plant, state_from_vector
from reference_model import sinusoidal_inputs

from quadcosim.contract import VehicleState
from quadcosim.errors import InputError
from quadcosim.fmu.build import MODEL_IDENTIFIER
from quadcosim.fmu.plant import CLOSED_MESSAGE, INPUT_NAMES, Plant, PlantError
from quadcosim.vehicle import VehicleParams

DEFAULT = VehicleParams()
HOVER_N = DEFAULT.hover_thrust_n / 4.0  # also the XML start value of f1..f4
WRENCH = ("U1", "U2", "U3", "U4")


@dataclass(frozen=True)
class RawParams(VehicleParams):
    """VehicleParams that hand the FMU one unchecked value, to reach the FMU's own range checks."""

    override: tuple[str, float] = ("m", 1.4)

    def fmu_parameters(self) -> dict[str, float]:
        return {**super().fmu_parameters(), self.override[0]: self.override[1]}


def _wrench(params: VehicleParams, f: np.ndarray) -> np.ndarray:
    """U1..U4 of applied rotor thrusts f (4,) for the '+' layout (readme.md)."""
    arm, k_m = params.arm_length_m, params.torque_coeff_m
    return np.array(
        [f.sum(), arm * (f[1] - f[3]), arm * (f[2] - f[0]), k_m * (f[0] - f[1] + f[2] - f[3])]
    )


@pytest.mark.parametrize("tau_motor_s", [0.0, 0.01])
def test_rotor_commands_are_clamped_to_zero_and_f_max(make_plant, tau_motor_s) -> None:
    params = VehicleParams(motor_time_constant_s=tau_motor_s)
    f_max = params.max_rotor_thrust_n
    commands = np.array([1.5 * f_max, -1.0, HOVER_N, 1.2 * HOVER_N])
    plant = make_plant(params, step_s=0.01)
    plant.reset(VehicleState.hover_at(np.array([0.0, 0.0, 5.0])))
    steps = 1 if tau_motor_s == 0.0 else 100  # with lag: settle for 100 time constants
    run = run_plant(plant, constant_commands(commands, steps))
    applied = np.array([f_max, 0.0, HOVER_N, 1.2 * HOVER_N])
    np.testing.assert_allclose(
        run.columns(*WRENCH)[-1], _wrench(params, applied), rtol=1e-12, atol=1e-15
    )


def test_motor_lag_is_first_order(make_plant) -> None:
    """Rotor states start at the initial commands (XML start: hover) and follow 1 - exp(-t/τ)."""
    tau_s, step_s, steps = 0.05, 0.01, 20
    params = VehicleParams(motor_time_constant_s=tau_s)
    plant = make_plant(params, step_s=step_s)
    plant.reset(VehicleState.hover_at(np.array([0.0, 0.0, 5.0])))
    commands = HOVER_N * np.array([1.2, 1.3, 1.1, 1.0])
    run = run_plant(plant, constant_commands(commands, steps))
    t = np.arange(steps + 1) * step_s
    start, target = _wrench(params, np.full(4, HOVER_N)), _wrench(params, commands)
    expected = target + (start - target) * np.exp(-t / tau_s)[:, None]
    np.testing.assert_allclose(run.columns(*WRENCH), expected, rtol=0, atol=1e-8)
    at_tau = round(tau_s / step_s)
    assert run["U1"][at_tau] == pytest.approx(target[0] + (start[0] - target[0]) / math.e, abs=1e-8)


def test_without_lag_the_command_applies_at_once(make_plant) -> None:
    plant = make_plant(step_s=0.01)
    plant.reset(VehicleState.hover_at(np.array([0.0, 0.0, 5.0])))
    commands = HOVER_N * np.array([1.2, 1.3, 1.1, 1.0])
    run = run_plant(plant, constant_commands(commands, 1))
    np.testing.assert_allclose(
        run.columns(*WRENCH)[1], _wrench(DEFAULT, commands), rtol=1e-15, atol=1e-17
    )


class RawInstance:
    """One FMU2Slave instance stepped by hand (no Plant), to share one loaded library."""

    def __init__(self, unzipped: str, mass_kg: float, name: str, step_s: float) -> None:
        description = read_model_description(unzipped)
        self.refs = {v.name: v.valueReference for v in description.modelVariables}
        self.outputs = [
            v.valueReference for v in description.modelVariables if v.causality == "output"
        ]
        self.slave = FMU2Slave(
            guid=description.guid,
            unzipDirectory=unzipped,
            modelIdentifier=MODEL_IDENTIFIER,
            instanceName=name,
        )
        self.slave.instantiate()
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.slave.setReal([self.refs["m"]], [mass_kg])
        self.slave.exitInitializationMode()
        self.step_s, self.steps = step_s, 0

    def step(self, inputs: np.ndarray) -> list[float]:
        self.slave.setReal([self.refs[n] for n in INPUT_NAMES], list(inputs))
        self.slave.doStep(
            currentCommunicationPoint=self.steps * self.step_s, communicationStepSize=self.step_s
        )
        self.steps += 1
        return self.slave.getReal(self.outputs)

    def free(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


def test_two_instances_in_one_library_step_independently(fmu_path: Path, tmp_path: Path) -> None:
    unzipped = extract(str(fmu_path), unzipdir=str(tmp_path / "fmu"))
    step_s, steps, masses = 0.01, 150, (1.4, 1.6)
    commands, force = sinusoidal_inputs(DEFAULT, np.arange(steps) * step_s)
    inputs = np.hstack([commands, force])

    def alone(mass_kg: float) -> np.ndarray:
        instance = RawInstance(unzipped, mass_kg, f"alone-{mass_kg}", step_s)
        try:
            return np.array([instance.step(u) for u in inputs])
        finally:
            instance.free()

    pair = [RawInstance(unzipped, m, f"pair-{m}", step_s) for m in masses]
    try:
        assert pair[0].slave.dll._handle == pair[1].slave.dll._handle  # one library, two instances
        interleaved = np.array([[instance.step(u) for instance in pair] for u in inputs])
    finally:
        for instance in pair:
            instance.free()
    separate = [alone(m) for m in masses]
    for i in range(2):
        np.testing.assert_array_equal(interleaved[:, i], separate[i])
    z = pair[0].outputs.index(pair[0].refs["z"])
    assert abs(separate[0][-1, z] - separate[1][-1, z]) > 0.1  # the masses really differ


INVALID_PARAMETERS = [
    ("m", 0.0, ">"),
    ("m", -1.5, ">"),
    ("Ixx", 0.0, ">"),
    ("Iyy", -0.02, ">"),
    ("Izz", 0.0, ">"),
    ("f_max", -2.0, ">"),
    ("l", 0.0, ">"),
    ("k_m", -0.5, ">"),
    ("tau_motor", -0.25, ">="),
    ("g", -1.0, ">="),
    ("m", math.nan, "finite"),
    ("Izz", math.inf, "finite"),
]


def _expected_message(name: str, value: float, rule: str) -> str:
    """The FMU's log text (C printf %.17g of the value, %g when it is not finite)."""
    if rule == "finite":
        return f"{name} must be finite, got {value:g}"
    return f"{name} must be {rule} 0, got {value:.17g}"


def _assert_reported(error: PlantError, function: str, text: str) -> None:
    assert error.function == function
    assert text in error.messages[-1]
    assert text in str(error)


@pytest.mark.parametrize(
    ("name", "value", "rule"),
    INVALID_PARAMETERS,
    ids=[f"{n}={v}" for n, v, _ in INVALID_PARAMETERS],
)
def test_an_invalid_parameter_is_rejected_by_name_and_value(make_plant, name, value, rule) -> None:
    plant = make_plant(RawParams(override=(name, value)))
    with pytest.raises(PlantError) as caught:
        plant.reset()
    _assert_reported(
        caught.value, fmi_function(plant, "fmi2SetReal"), _expected_message(name, value, rule)
    )


@pytest.mark.parametrize("h_s", [0.0, -0.001, 1e-300, 1e-12, 9.99e-6, 0.0101, 1.0])
def test_an_internal_step_outside_its_range_is_rejected(make_plant, h_s) -> None:
    plant = make_plant(integration_step_s=h_s)
    with pytest.raises(PlantError) as caught:
        plant.reset()
    text = f"h_internal must be within [1e-05, 0.01] s, got {h_s:.17g}"
    _assert_reported(caught.value, fmi_function(plant, "fmi2SetReal"), text)


@pytest.mark.parametrize("h_s", [1e-5, 0.01])
def test_the_internal_step_range_is_closed(make_plant, h_s) -> None:
    plant = make_plant(step_s=0.01, integration_step_s=h_s)
    plant.reset(VehicleState.hover_at(np.array([0.0, 0.0, 1.0])))
    assert plant.step(np.full(4, HOVER_N)).position_m[2] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize(
    ("index", "value", "text"),
    [
        (7, 1.6, "theta0 must be within [-pi/2, pi/2], got 1.6000000000000001"),
        (7, -math.pi, "theta0 must be within [-pi/2, pi/2], got -3.1415926535897931"),
        (0, math.nan, "x0 must be finite, got nan"),
        (11, -math.inf, "r0 must be finite, got -inf"),
    ],
    ids=["theta0=1.6", "theta0=-pi", "x0=nan", "r0=-inf"],
)
def test_an_invalid_initial_state_is_rejected(make_plant, index, value, text) -> None:
    initial = np.zeros(12)
    initial[index] = value
    plant = make_plant()
    with pytest.raises(PlantError) as caught:
        plant.reset(state_from_vector(initial))
    _assert_reported(caught.value, fmi_function(plant, "fmi2SetReal"), text)


@pytest.mark.parametrize("step_s", [0.0105, 0.0005])
def test_a_communication_step_off_the_internal_grid_is_rejected(make_plant, step_s) -> None:
    plant = make_plant(step_s=step_s)
    plant.reset()
    with pytest.raises(PlantError) as caught:
        plant.step(np.full(4, HOVER_N))
    text = f"communicationStepSize {step_s:.17g} is not a multiple of h_internal {0.001:.17g}"
    _assert_reported(caught.value, fmi_function(plant, "fmi2DoStep"), text)


@pytest.mark.parametrize(
    ("index", "value"),
    [(0, math.nan), (2, math.inf), (5, -math.inf)],
    ids=["f1=nan", "f3=inf", "Fy=-inf"],
)
def test_a_non_finite_input_is_rejected_by_name_and_value(make_plant, index, value) -> None:
    plant = make_plant(step_s=0.01)
    plant.reset()
    plant.step(np.full(4, HOVER_N))  # one good step first: the error then happens mid-run
    inputs = np.concatenate([np.full(4, HOVER_N), np.zeros(3)])
    inputs[index] = value
    with pytest.raises(PlantError) as caught:
        plant.step(inputs[:4], inputs[4:])
    text = f"input {INPUT_NAMES[index]} must be finite, got {value:g}"
    _assert_reported(caught.value, fmi_function(plant, "fmi2SetReal"), text)


@pytest.mark.parametrize("step_s", [0.0, -0.01, math.nan])
def test_a_non_positive_communication_step_is_an_input_error(step_s) -> None:
    text = f"Plant.step_s must be > 0, got {step_s!r}"
    with pytest.raises(InputError, match=re.escape(text)) as caught:
        Plant(step_s=step_s)
    assert isinstance(caught.value, ValueError)


def test_an_fmu_with_other_inputs_is_rejected_on_open(
    versioned_fmu_path: Path, tmp_path: Path
) -> None:
    """The Plant sizes its input buffer from the XML and writes f1..f4, Fx Fy Fz into it."""
    other = tmp_path / "Other.fmu"
    with zipfile.ZipFile(versioned_fmu_path) as source, zipfile.ZipFile(other, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'name="Fz"', b'name="Fw"')
            target.writestr(item, data)
    plant = Plant(fmu_path=other)
    with pytest.raises(InputError, match="has the inputs f1, f2, f3, f4, Fx, Fy, Fw; the Plant"):
        plant.open()
    assert plant.variables is None


def test_before_open_and_after_close_the_plant_fails_cleanly(make_plant) -> None:
    unopened = Plant()
    assert unopened.variables is None
    with pytest.raises(RuntimeError, match="call open"):
        unopened.output_names  # noqa: B018
    plant = make_plant()
    plant.reset()
    plant.close()
    with pytest.raises(PlantError) as caught:  # the instance is freed: the FMU refuses, no crash
        plant.step(np.full(4, HOVER_N))
    assert caught.value.function == fmi_function(plant, "fmi2SetReal")
    assert caught.value.messages == [CLOSED_MESSAGE]


def test_each_plant_reads_its_own_messages(make_plant) -> None:
    """Two open Plants: an error of one is in its own log and error, not in the other's."""
    first, second = make_plant(), make_plant()
    first.reset()
    second.reset()
    with pytest.raises(PlantError) as caught:
        first.step(np.array([math.nan, HOVER_N, HOVER_N, HOVER_N]))
    assert "input f1 must be finite, got nan" in str(caught.value)
    assert list(second.log) == []
    with pytest.raises(PlantError) as caught:
        second.step(np.full(4, HOVER_N), np.array([0.0, math.inf, 0.0]))
    assert "input Fy must be finite, got inf" in str(caught.value)
    assert len(first.log) == 1
