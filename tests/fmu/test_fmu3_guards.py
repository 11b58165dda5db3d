"""The FMI 3.0 build guards its entries as the FMI 2.0 one does: NULL instances, calls in the wrong
state, out-of-range arguments and bad values return fmi3Error with a message, and FMI 3.0's own
arguments (instantiation, nValues, fmi3DoStep's reports, the independent variable) are checked."""

from __future__ import annotations

import ctypes
import math
from collections.abc import Iterator
from pathlib import Path

import fmi3_raw as raw
import pytest
from fmpy import extract

from quadcosim.fmu.description import GUID, INSTANTIATION_TOKEN
from quadcosim.fmu.variables import FmuVariables, read_variables

H_S = 0.001  # the default h_internal
TIME_VR = 55  # config.h vr_time: after the 55 model variables


@pytest.fixture(scope="module")
def library(fmu3_path: Path, tmp_path_factory: pytest.TempPathFactory) -> raw.Fmi3Library:
    unzipped = extract(str(fmu3_path), unzipdir=str(tmp_path_factory.mktemp("fmu3-raw")))
    return raw.Fmi3Library(Path(unzipped))


@pytest.fixture(scope="module")
def variables(fmu3_path: Path) -> FmuVariables:
    return read_variables(fmu3_path)


@pytest.fixture
def instance(library: raw.Fmi3Library, variables: FmuVariables) -> Iterator[raw.LiveInstance]:
    live = raw.LiveInstance(library, variables.guid)
    yield live
    live.free()


@pytest.fixture
def running(instance: raw.LiveInstance) -> raw.LiveInstance:
    """An instance initialised with the defaults (hover at the origin), at t = 0."""
    instance.initialise()
    return instance


def _assert_refused(instance: raw.LiveInstance, status: int, text: str) -> None:
    assert status == raw.FMI3_ERROR
    assert instance.messages, "no message logged"
    assert instance.messages[-1] == (raw.FMI3_ERROR, text)


def _recover(instance: raw.LiveInstance) -> None:
    """From the Error state, fmi3Reset starts over: initialise and step again."""
    assert instance("fmi3Reset") == raw.FMI3_OK
    instance.initialise()
    assert instance.do_step(0.0, 0.01) == raw.FMI3_OK


def test_the_description_token_is_the_c_token_and_not_the_guid(variables: FmuVariables) -> None:
    assert variables.guid == INSTANTIATION_TOKEN != GUID
    assert variables.fmi_version == "3.0"


def test_the_library_reports_fmi_3(library: raw.Fmi3Library) -> None:
    assert library.dll.fmi3GetVersion() == b"3.0"


@pytest.mark.parametrize("name", list(raw.STATUS_FUNCTIONS))
def test_every_function_refuses_a_null_instance(library: raw.Fmi3Library, name: str) -> None:
    assert library.call(name, None, *raw.null_arguments(name)) == raw.FMI3_ERROR


def test_freeing_a_null_instance_is_harmless(library: raw.Fmi3Library) -> None:
    library.dll.fmi3FreeInstance(None)


@pytest.mark.parametrize("name", raw.UNSUPPORTED_FUNCTIONS)
def test_an_unsupported_function_is_refused_by_name(instance: raw.LiveInstance, name: str) -> None:
    status = instance(name, *raw.null_arguments(name))
    _assert_refused(instance, status, f"{name} is not supported by this FMU")


@pytest.mark.parametrize("name", raw.TYPES_WITHOUT_VARIABLES)
def test_a_type_without_variables_gets_zero_of_them(instance: raw.LiveInstance, name) -> None:
    assert instance(name, *raw.null_arguments(name)) == raw.FMI3_OK
    arguments = raw.null_arguments(name)
    arguments[1] = 1  # one value reference, and it NULL
    _assert_refused(instance, instance(name, *arguments), f"{name}: valueReferences is NULL")


def test_instantiate_refuses_what_it_cannot_serve(
    library: raw.Fmi3Library, variables: FmuVariables
) -> None:
    log = raw.Messages()
    update = raw.fmi3IntermediateUpdateCallback()
    token = variables.guid.encode()

    def instantiate(token: bytes | None, event_mode: bool = False, n_required: int = 0):
        required = (ctypes.c_uint * 1)(7)
        return library.dll.fmi3InstantiateCoSimulation(
            b"x", token, None, False, False, event_mode, False, required, n_required, None,
            log.callback, update,
        )  # fmt: skip

    refusals = [
        (instantiate(b"{wrong}"), f"wrong instantiationToken {{wrong}}, expected {token.decode()}"),
        (instantiate(GUID.encode()), f"wrong instantiationToken {GUID}"),  # never the FMI 2 GUID
        (instantiate(None), "wrong instantiationToken (null)"),
        (instantiate(token, event_mode=True), "eventModeUsed is not supported"),
        (instantiate(token, n_required=1), "no variable can be an intermediate variable, 1"),
    ]
    for (component, text), (status, message) in zip(refusals, log.messages, strict=True):
        assert component is None
        assert status == raw.FMI3_ERROR
        assert message.startswith("fmi3InstantiateCoSimulation: ")
        assert text in message
    assert library.dll.fmi3InstantiateModelExchange(
        b"x", token, None, False, False, None, log.callback
    ) is None  # fmt: skip
    assert log.messages[-1][1] == "fmi3InstantiateModelExchange: only Co-Simulation is supported"
    assert library.dll.fmi3InstantiateScheduledExecution(
        b"x", token, None, False, False, None, log.callback, raw.fmi3ClockUpdateCallback(),
        raw.fmi3LockPreemptionCallback(), raw.fmi3UnlockPreemptionCallback(),
    ) is None  # fmt: skip
    assert log.messages[-1][1] == (
        "fmi3InstantiateScheduledExecution: only Co-Simulation is supported"
    )
    # A NULL name and no logger are allowed, and early return (which never happens).
    live = library.dll.fmi3InstantiateCoSimulation(
        None, token, None, False, False, False, True, None, 0, None, raw.fmi3LogMessageCallback(),
        update,
    )  # fmt: skip
    assert live is not None
    library.dll.fmi3FreeInstance(live)


DO_STEP_ARGUMENTS = [
    (0.0, math.inf, "communicationStepSize must be finite, got inf"),
    (math.nan, 0.01, "currentCommunicationPoint must be finite, got nan"),
    (0.0, 0.0, "communicationStepSize must be > 0, got 0"),
    (0.0, -0.01, "communicationStepSize must be > 0, got -0.01"),
    (
        0.0,
        1e20,
        "communicationStepSize 1e+20 needs 1e+23 internal steps, more than the limit 10000000",
    ),
    (
        0.0,
        0.0105,
        "communicationStepSize 0.010500000000000001 is not a multiple of h_internal 0.001",
    ),
    (0.02, 0.01, "expected currentCommunicationPoint = 0, got 0.02"),
]


@pytest.mark.parametrize(
    ("current_s", "step_s", "text"),
    DO_STEP_ARGUMENTS,
    ids=[f"doStep({c}, {s})" for c, s, _ in DO_STEP_ARGUMENTS],
)
def test_a_do_step_out_of_range_is_refused(running, current_s, step_s, text) -> None:
    _assert_refused(running, running.do_step(current_s, step_s), text)
    assert running.last_time.value == 0.0  # nothing was integrated, and fmi3DoStep says so
    assert not (running.event.value or running.terminate.value or running.early.value)
    _assert_refused(
        running,
        running.do_step(0.0, 0.01),
        "fmi3DoStep is not allowed in state Error (allowed: StepMode)",
    )
    _recover(running)


def test_do_step_reports_the_time_it_reached(running: raw.LiveInstance) -> None:
    for k in range(3):
        assert running.do_step(k * 0.01, 0.01) == raw.FMI3_OK
        assert running.last_time.value == pytest.approx((k + 1) * 0.01, rel=1e-15)
        assert not (running.event.value or running.terminate.value or running.early.value)
    status, (t_s,) = running.get_float64([TIME_VR])
    assert status == raw.FMI3_OK and t_s == running.last_time.value


def test_do_step_needs_somewhere_to_report(running: raw.LiveInstance) -> None:
    flag = ctypes.byref(ctypes.c_bool())
    status = running("fmi3DoStep", 0.0, 0.01, True, flag, None, flag, None)
    text = (
        "fmi3DoStep: eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime "
        "is NULL"
    )
    _assert_refused(running, status, text)


def test_a_diverging_step_is_undone_and_reported(
    running: raw.LiveInstance, variables: FmuVariables
) -> None:
    """Fx = 1e308 overflows the velocity: refused, the instance keeps its last good time."""
    assert running.do_step(0.0, 0.01) == raw.FMI3_OK
    assert running.set_float64([variables.reference("Fx")], [1e308]) == raw.FMI3_OK
    status = running.do_step(0.01, 0.01)
    assert status == raw.FMI3_ERROR
    assert "became non-finite in the step from t = 0.01" in running.last_message()
    assert running.last_time.value == pytest.approx(0.01, rel=1e-15)


def _enter(instance: raw.LiveInstance) -> None:
    assert instance("fmi3EnterInitializationMode", False, 0.0, 0.0, False, 0.0) == raw.FMI3_OK


def _terminate(instance: raw.LiveInstance) -> None:
    instance.initialise()
    assert instance("fmi3Terminate") == raw.FMI3_OK


WRONG_STATE_CALLS = [
    (None, "fmi3DoStep", "Instantiated", "StepMode"),
    (_enter, "fmi3DoStep", "InitializationMode", "StepMode"),
    (_terminate, "fmi3DoStep", "Terminated", "StepMode"),
    (None, "fmi3ExitInitializationMode", "Instantiated", "InitializationMode"),
    (_enter, "fmi3EnterInitializationMode", "InitializationMode", "Instantiated"),
    (_terminate, "fmi3EnterInitializationMode", "Terminated", "Instantiated"),
    (None, "fmi3Terminate", "Instantiated", "StepMode, Error"),
    (_terminate, "fmi3SetFloat64", "Terminated", "Instantiated, InitializationMode, StepMode"),
]


@pytest.mark.parametrize(
    ("prepare", "function", "state", "allowed"),
    WRONG_STATE_CALLS,
    ids=[f"{f} in {s}" for _, f, s, _ in WRONG_STATE_CALLS],
)
def test_a_call_in_the_wrong_state_names_the_function_and_the_state(
    instance: raw.LiveInstance, variables: FmuVariables, prepare, function, state, allowed
) -> None:
    if prepare is not None:
        prepare(instance)
    if function == "fmi3DoStep":
        status = instance.do_step(0.0, 0.01)
    elif function == "fmi3SetFloat64":
        status = instance.set_float64([variables.reference("f1")], [1.0])
    elif function == "fmi3EnterInitializationMode":
        status = instance(function, False, 0.0, 0.0, False, 0.0)
    else:
        status = instance(function)
    text = f"{function} is not allowed in state {state} (allowed: {allowed})"
    _assert_refused(instance, status, text)
    _recover(instance)


def test_a_parameter_after_initialisation_is_refused(
    running: raw.LiveInstance, variables: FmuVariables
) -> None:
    status = running.set_float64([variables.reference("m")], [2.0])
    text = (
        "fmi3SetFloat64 of parameter m is not allowed in state StepMode "
        "(allowed: Instantiated, InitializationMode)"
    )
    _assert_refused(running, status, text)
    status, (mass,) = running.get_float64([variables.reference("m")])
    assert status == raw.FMI3_OK and mass == 1.4  # Get works in the Error state


@pytest.mark.parametrize(
    ("name", "value", "text"),
    [
        ("m", -1.0, "m must be > 0, got -1"),
        ("tau_motor", -0.25, "tau_motor must be >= 0, got -0.25"),
        ("h_internal", 0.1, "h_internal must be within [1e-05, 0.01] s, got 0.10000000000000001"),
        ("theta0", 1.6, "theta0 must be within [-pi/2, pi/2], got 1.6000000000000001"),
        ("x0", math.nan, "x0 must be finite, got nan"),
    ],
)
def test_a_bad_parameter_is_logged_and_refused(
    instance: raw.LiveInstance, variables: FmuVariables, name, value, text
) -> None:
    _assert_refused(instance, instance.set_float64([variables.reference(name)], [value]), text)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_non_finite_input_is_logged_and_refused(
    running: raw.LiveInstance, variables: FmuVariables, value: float
) -> None:
    assert running.do_step(0.0, 0.01) == raw.FMI3_OK
    status = running.set_float64([variables.reference("Fy")], [value])
    _assert_refused(running, status, f"input Fy must be finite, got {value:g} at t = 0.01")


def test_outputs_and_unknown_references_are_refused(
    running: raw.LiveInstance, variables: FmuVariables
) -> None:
    status = running.set_float64([variables.reference("x")], [1.0])
    _assert_refused(
        running, status, "Set Float64 is not allowed for value reference 29 (x, an output)"
    )
    _recover(running)
    status, _ = running.get_float64([TIME_VR + 1])
    _assert_refused(running, status, f"Get Float64: unknown value reference {TIME_VR + 1}")


def test_the_independent_variable_is_the_time_and_cannot_be_set(
    instance: raw.LiveInstance,
) -> None:
    instance.initialise(start_s=2.5)
    assert instance.do_step(2.5, 0.01) == raw.FMI3_OK
    status, (t_s,) = instance.get_float64([TIME_VR])
    assert status == raw.FMI3_OK and t_s == 2.5 + 10 * H_S
    status = instance.set_float64([TIME_VR], [0.0])
    text = (
        f"Set Float64 is not allowed for value reference {TIME_VR} (time, the independent variable)"
    )
    _assert_refused(instance, status, text)


def test_n_values_must_equal_the_value_references(
    running: raw.LiveInstance, variables: FmuVariables
) -> None:
    ref = variables.reference("z")
    status, _ = running.get_float64([ref, ref], n_values=1)
    text = "fmi3GetFloat64: nValues 1 differs from nValueReferences 2 (every variable is a scalar)"
    _assert_refused(running, status, text)
    _recover(running)
    status = running.set_float64([variables.reference("f1")], [1.0, 2.0])
    text = "fmi3SetFloat64: nValues 2 differs from nValueReferences 1 (every variable is a scalar)"
    _assert_refused(running, status, text)


def test_a_null_value_array_is_refused(running: raw.LiveInstance) -> None:
    status = running("fmi3GetFloat64", None, 1, None, 1)
    _assert_refused(running, status, "fmi3GetFloat64: valueReferences or values is NULL")


@pytest.mark.parametrize(
    ("arguments", "text"),
    [
        ((False, 0.0, math.nan, False, 0.0), "startTime must be finite, got nan"),
        ((True, -1e-6, 0.0, False, 0.0),
         "tolerance must be finite and > 0, got -9.9999999999999995e-07"),
        ((False, 0.0, 2.0, True, 1.0), "stopTime must be finite and >= startTime 2, got 1"),
    ],
)  # fmt: skip
def test_enter_initialization_mode_checks_its_times(
    instance: raw.LiveInstance, arguments, text
) -> None:
    _assert_refused(instance, instance("fmi3EnterInitializationMode", *arguments), text)


def test_debug_logging_needs_its_categories(instance: raw.LiveInstance) -> None:
    assert instance("fmi3SetDebugLogging", True, 0, None) == raw.FMI3_OK
    categories = (ctypes.c_char_p * 1)(b"logStatusError")
    assert instance("fmi3SetDebugLogging", True, 1, categories) == raw.FMI3_OK
    status = instance("fmi3SetDebugLogging", True, 2, None)
    _assert_refused(instance, status, "fmi3SetDebugLogging: categories is NULL, nCategories 2")


def test_messages_reach_the_logger_as_text(running: raw.LiveInstance) -> None:
    """FMI 3.0 passes the message itself, not a printf format: nothing is escaped."""
    _assert_refused(
        running, running.do_step(0.0, math.nan), "communicationStepSize must be finite, got nan"
    )
    assert "%" not in running.last_message()


def test_two_instances_step_independently(
    library: raw.Fmi3Library, variables: FmuVariables
) -> None:
    """A second instance stepped in between ends bit for bit as a lone one."""
    z, f1, m = (variables.reference(n) for n in ("z", "f1", "m"))

    def run(instances: list[raw.LiveInstance]) -> list[float]:
        for instance, mass in zip(instances, (1.4, 1.6), strict=False):
            instance.initialise({m: mass})
        for k in range(50):
            for instance in instances:
                assert instance.set_float64([f1], [3.5 + 0.01 * k]) == raw.FMI3_OK
                assert instance.do_step(k * 0.01, 0.01) == raw.FMI3_OK
        return [instance.get_float64([z])[1][0] for instance in instances]

    alone = raw.LiveInstance(library, variables.guid, "alone")
    pair = [raw.LiveInstance(library, variables.guid, n) for n in ("first", "second")]
    try:
        (z_alone,) = run([alone])
        z_first, z_second = run(pair)
    finally:
        for instance in (alone, *pair):
            instance.free()
    assert z_first == z_alone
    assert abs(z_second - z_first) > 1e-3  # the masses really differ
