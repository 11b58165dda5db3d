"""Every exported FMI function of the Quadrotor FMU guards its entry: NULL instances, calls in the
wrong state, and out-of-range arguments return fmi2Error with a message, and never run away."""

from __future__ import annotations

import ctypes
import math
import time
from collections.abc import Iterator

import fmi2_raw as raw
import pytest
from fmpy.fmi2 import fmi2CallbackFunctions

from quadcosim.fmu.variables import FmuVariables

STEP_LIMIT = 10_000_000  # MAX_STEPS_PER_DO_STEP of config.h, in docs/fmu.md
OVER_LIMIT = "more than the limit 10000000"
H_S = 0.001  # the default h_internal
QUICK_S = 1.0  # a refused call returns at once; before the guards, doStep(0, 1e15) ran for minutes


@pytest.fixture
def instance(
    fmu_library: raw.Fmi2Library, fmu_variables: FmuVariables
) -> Iterator[raw.LiveInstance]:
    live = raw.LiveInstance(fmu_library, fmu_variables.guid)
    yield live
    live.free()


@pytest.fixture
def running(instance: raw.LiveInstance) -> raw.LiveInstance:
    """An instance initialised with the defaults (hover at the origin), at t = 0."""
    instance.initialise()
    return instance


def _assert_refused(instance: raw.LiveInstance, status: int, text: str) -> None:
    assert status == raw.FMI2_ERROR
    assert instance.messages, "no message logged"
    assert instance.messages[-1] == (raw.FMI2_ERROR, text)


@pytest.mark.parametrize("name", list(raw.STATUS_FUNCTIONS))
def test_every_function_refuses_a_null_instance(fmu_library: raw.Fmi2Library, name: str) -> None:
    assert fmu_library.call(name, None, *raw.null_arguments(name)) == raw.FMI2_ERROR


def test_freeing_a_null_instance_is_harmless(fmu_library: raw.Fmi2Library) -> None:
    fmu_library.dll.fmi2FreeInstance(None)


@pytest.mark.parametrize("name", raw.UNSUPPORTED_FUNCTIONS)
def test_an_unsupported_function_is_refused_by_name(instance: raw.LiveInstance, name: str) -> None:
    status = instance(name, *raw.null_arguments(name))
    _assert_refused(instance, status, f"{name} is not supported by this FMU")


def test_a_type_without_variables_gets_zero_of_them(instance: raw.LiveInstance) -> None:
    assert instance("fmi2GetInteger", None, 0, None) == raw.FMI2_OK
    status = instance("fmi2GetInteger", None, 1, None)
    _assert_refused(instance, status, "fmi2GetInteger: vr is NULL")


def test_instantiate_refuses_what_it_cannot_serve(
    fmu_library: raw.Fmi2Library, fmu_variables: FmuVariables
) -> None:
    callbacks = raw.LiveInstance(fmu_library, fmu_variables.guid).callbacks
    guid = fmu_variables.guid.encode()
    instantiate = fmu_library.dll.fmi2Instantiate
    assert instantiate(b"x", 1, b"{wrong}", b"", callbacks, 0, 0) is None
    assert instantiate(b"x", 0, guid, b"", callbacks, 0, 0) is None  # Model Exchange
    assert instantiate(b"x", 1, None, b"", callbacks, 0, 0) is None
    assert instantiate(b"x", 1, guid, b"", None, 0, 0) is None
    assert instantiate(b"x", 1, guid, b"", fmi2CallbackFunctions(), 0, 0) is None
    live = instantiate(None, 1, guid, None, callbacks, 0, 0)  # a NULL name is allowed
    assert live is not None
    fmu_library.dll.fmi2FreeInstance(live)


DO_STEP_ARGUMENTS = [
    (0.0, math.inf, "communicationStepSize must be finite, got inf"),
    (0.0, -math.inf, "communicationStepSize must be finite, got -inf"),
    (0.0, math.nan, "communicationStepSize must be finite, got nan"),
    (math.nan, 0.01, "currentCommunicationPoint must be finite, got nan"),
    (-math.inf, 0.01, "currentCommunicationPoint must be finite, got -inf"),
    (0.0, 0.0, "communicationStepSize must be > 0, got 0"),
    (0.0, -0.01, "communicationStepSize must be > 0, got -0.01"),
    (
        0.0,
        1e300,
        "communicationStepSize 1e+300 needs 1e+303 internal steps, more than the limit 10000000",
    ),
    (
        0.0,
        1e20,
        "communicationStepSize 1e+20 needs 1e+23 internal steps, more than the limit 10000000",
    ),
    (
        0.0,
        1e15,
        "communicationStepSize 1e+15 needs 1e+18 internal steps, more than the limit 10000000",
    ),
    (
        0.0,
        10000.001,
        f"communicationStepSize 10000.001 needs 10000001 internal steps, {OVER_LIMIT}",
    ),
    (
        0.0,
        5e-324,
        "communicationStepSize 4.9406564584124654e-324 is not a multiple of h_internal 0.001",
    ),
    (
        0.0,
        0.0105,
        "communicationStepSize 0.010500000000000001 is not a multiple of h_internal 0.001",
    ),
    (0.02, 0.01, "expected currentCommunicationPoint = 0, got 0.02"),
    (1e300, 0.01, "expected currentCommunicationPoint = 0, got 1.0000000000000001e+300"),
]


@pytest.mark.parametrize(
    ("current_s", "step_s", "text"),
    DO_STEP_ARGUMENTS,
    ids=[f"doStep({c}, {s})" for c, s, _ in DO_STEP_ARGUMENTS],
)
def test_a_do_step_out_of_range_is_refused_at_once(running, current_s, step_s, text) -> None:
    started = time.perf_counter()
    status = running("fmi2DoStep", current_s, step_s, 1)
    assert time.perf_counter() - started < QUICK_S
    _assert_refused(running, status, text)
    assert running.last_successful_time() == 0.0  # nothing was integrated
    # The instance is now in the Error state: only fmi2Reset brings it back.
    _assert_refused(
        running,
        running("fmi2DoStep", 0.0, 0.01, 1),
        "fmi2DoStep is not allowed in state Error (allowed: StepComplete)",
    )
    assert running("fmi2Reset") == raw.FMI2_OK
    running.initialise()
    assert running("fmi2DoStep", 0.0, 0.01, 1) == raw.FMI2_OK
    assert running.last_successful_time() == pytest.approx(0.01, rel=1e-15)


def test_the_step_limit_is_inclusive(
    instance: raw.LiveInstance, fmu_variables: FmuVariables
) -> None:
    """At h = 1e-5: 10^7 internal steps (100 s) in one call run, 10^7 + 1 are refused."""
    h_s = 1e-5
    instance.initialise({fmu_variables.reference("h_internal"): h_s})
    assert instance("fmi2DoStep", 0.0, STEP_LIMIT * h_s, 1) == raw.FMI2_OK
    assert instance.last_successful_time() == STEP_LIMIT * h_s
    status, (z,) = instance.get_real([fmu_variables.reference("z")])
    assert status == raw.FMI2_OK and z == pytest.approx(0.0, abs=1e-9)  # hovered for 100 s
    status = instance("fmi2DoStep", STEP_LIMIT * h_s, (STEP_LIMIT + 1) * h_s, 1)
    _assert_refused(
        instance,
        status,
        f"communicationStepSize 100.00001 needs 10000001 internal steps, {OVER_LIMIT}",
    )


def _enter(instance: raw.LiveInstance) -> None:
    assert instance("fmi2EnterInitializationMode") == raw.FMI2_OK


def _init(instance: raw.LiveInstance) -> None:
    instance.initialise()


def _terminate(instance: raw.LiveInstance) -> None:
    instance.initialise()
    assert instance("fmi2Terminate") == raw.FMI2_OK


WRONG_STATE_CALLS = [
    # (what brings the instance to its state, the call, the expected message)
    (None, ("fmi2DoStep", 0.0, 0.01, 1), "fmi2DoStep is not allowed in state Instantiated"),
    (_enter, ("fmi2DoStep", 0.0, 0.01, 1), "fmi2DoStep is not allowed in state InitializationMode"),
    (_terminate, ("fmi2DoStep", 0.0, 0.01, 1), "fmi2DoStep is not allowed in state Terminated"),
    (
        None,
        ("fmi2ExitInitializationMode",),
        "fmi2ExitInitializationMode is not allowed in state Instantiated",
    ),
    (
        _enter,
        ("fmi2EnterInitializationMode",),
        "fmi2EnterInitializationMode is not allowed in state InitializationMode",
    ),
    (
        _init,
        ("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0),
        "fmi2SetupExperiment is not allowed in state StepComplete",
    ),
    (
        _enter,
        ("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0),
        "fmi2SetupExperiment is not allowed in state InitializationMode",
    ),
    (None, ("fmi2Terminate",), "fmi2Terminate is not allowed in state Instantiated"),
    (_terminate, ("fmi2Terminate",), "fmi2Terminate is not allowed in state Terminated"),
]
ALLOWED = {
    "fmi2DoStep": "StepComplete",
    "fmi2ExitInitializationMode": "InitializationMode",
    "fmi2EnterInitializationMode": "Instantiated",
    "fmi2SetupExperiment": "Instantiated",
    "fmi2Terminate": "StepComplete, Error",
}


@pytest.mark.parametrize(
    ("prepare", "call", "text"), WRONG_STATE_CALLS, ids=[t for _, _, t in WRONG_STATE_CALLS]
)
def test_a_call_in_the_wrong_state_names_the_function_and_the_state(
    instance: raw.LiveInstance, prepare, call, text
) -> None:
    if prepare is not None:
        prepare(instance)
    status = instance(*call)
    _assert_refused(instance, status, f"{text} (allowed: {ALLOWED[call[0]]})")
    assert instance("fmi2Reset") == raw.FMI2_OK  # the way out of the Error state
    instance.initialise()
    assert instance("fmi2DoStep", 0.0, 0.01, 1) == raw.FMI2_OK


def test_a_parameter_after_initialisation_is_refused(
    running: raw.LiveInstance, fmu_variables: FmuVariables
) -> None:
    status = running.set_real([fmu_variables.reference("m")], [2.0])
    text = (
        "fmi2SetReal of parameter m is not allowed in state StepComplete "
        "(allowed: Instantiated, InitializationMode)"
    )
    _assert_refused(running, status, text)
    status, (mass,) = running.get_real([fmu_variables.reference("m")])
    assert status == raw.FMI2_OK and mass == 1.4


def test_inputs_after_terminate_are_refused(
    instance: raw.LiveInstance, fmu_variables: FmuVariables
) -> None:
    _terminate(instance)
    status = instance.set_real([fmu_variables.reference("f1")], [1.0])
    text = (
        "fmi2SetReal is not allowed in state Terminated "
        "(allowed: Instantiated, InitializationMode, StepComplete)"
    )
    _assert_refused(instance, status, text)


@pytest.mark.parametrize(
    ("arguments", "text"),
    [
        ((0, 0.0, math.nan, 0, 0.0), "startTime must be finite, got nan"),
        ((0, 0.0, math.inf, 0, 0.0), "startTime must be finite, got inf"),
        ((1, -1e-6, 0.0, 0, 0.0), "tolerance must be finite and > 0, got -9.9999999999999995e-07"),
        ((1, math.nan, 0.0, 0, 0.0), "tolerance must be finite and > 0, got nan"),
        ((0, 0.0, 2.0, 1, 1.0), "stopTime must be finite and >= startTime 2, got 1"),
        ((0, 0.0, 0.0, 1, math.inf), "stopTime must be finite and >= startTime 0, got inf"),
    ],
)
def test_setup_experiment_checks_its_times(instance: raw.LiveInstance, arguments, text) -> None:
    _assert_refused(instance, instance("fmi2SetupExperiment", *arguments), text)


def test_setup_experiment_takes_a_start_time_and_a_stop_time(
    instance: raw.LiveInstance, fmu_variables: FmuVariables
) -> None:
    assert instance("fmi2SetupExperiment", 1, 1e-6, 2.5, 1, 3.0) == raw.FMI2_OK
    _enter(instance)
    assert instance("fmi2ExitInitializationMode") == raw.FMI2_OK
    assert instance("fmi2DoStep", 2.5, 0.01, 1) == raw.FMI2_OK
    assert instance.last_successful_time() == 2.5 + 10 * H_S


def test_debug_logging_needs_its_categories(instance: raw.LiveInstance) -> None:
    assert instance("fmi2SetDebugLogging", 1, 0, None) == raw.FMI2_OK
    categories = (ctypes.c_char_p * 1)(b"logStatusError")
    assert instance("fmi2SetDebugLogging", 1, 1, categories) == raw.FMI2_OK
    status = instance("fmi2SetDebugLogging", 1, 2, None)
    _assert_refused(instance, status, "fmi2SetDebugLogging: categories is NULL, nCategories 2")


def test_a_null_value_array_is_refused(running: raw.LiveInstance) -> None:
    _assert_refused(
        running, running("fmi2GetReal", None, 1, None), "fmi2GetReal: vr or value is NULL"
    )


def test_only_the_last_successful_time_is_a_real_status(running: raw.LiveInstance) -> None:
    value = ctypes.c_double()
    status = running("fmi2GetRealStatus", 0, ctypes.byref(value))  # fmi2DoStepStatus
    text = (
        "fmi2GetRealStatus of a kind other than fmi2LastSuccessfulTime is not supported by this FMU"
    )
    _assert_refused(running, status, text)


def test_last_successful_time_needs_somewhere_to_write(running: raw.LiveInstance) -> None:
    status = running("fmi2GetRealStatus", 2, None)
    _assert_refused(running, status, "fmi2GetRealStatus: value is NULL")
