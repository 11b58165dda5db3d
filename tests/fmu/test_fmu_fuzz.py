"""Fuzzing the Quadrotor FMU's exported functions: random call sequences with random values.

A hypothesis state machine drives one instance through ctypes: setup, parameters, inputs,
initialisation, steps, terminate, reset, unsupported and NULL-instance calls, in any order, with
values drawn from NaN, ±inf, huge, tiny, negative and ordinary numbers. A Python model of the FMI
state machine and of the FMU's documented checks (docs/fmu.md, "Guards") predicts every status; the
FMU must agree, log a message naming the function, state or variable for every error, report the
time it really integrated to, and keep its outputs finite outside the Error state. A second
instance, stepped in between, must end bit for bit where a lone instance ends (no shared state).
A crash would kill the test process, which fails the run.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from fmi2_raw import (
    FMI2_ERROR,
    FMI2_OK,
    STATUS_FUNCTIONS,
    UNSUPPORTED_FUNCTIONS,
    Fmi2Library,
    LiveInstance,
    null_arguments,
)
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.configuration import set_hypothesis_home_dir
from hypothesis.stateful import (
    RuleBasedStateMachine,
    initialize,
    invariant,
    rule,
    run_state_machine_as_test,
)

from quadcosim.fmu.variables import FmuVariables

STEP_LIMIT = 10_000_000  # MAX_STEPS_PER_DO_STEP
STEP_TOLERANCE = 1e-9  # model.c: relative tolerance of "a multiple of h_internal"
H_MIN_S, H_MAX_S, H_DEFAULT_S = 1e-5, 1e-2, 1e-3
MOST_STEPS_FUZZED = 20_000  # legal steps longer than this are skipped, to keep the test quick
SETTINGS = settings(
    max_examples=150,
    stateful_step_count=40,
    deadline=None,
    database=None,  # write no .hypothesis/ folder into the checkout
    suppress_health_check=[HealthCheck.too_slow],
)

INPUTS = ("f1", "f2", "f3", "f4", "Fx", "Fy", "Fz")
POSITIVE = ("m", "Ixx", "Iyy", "Izz", "l", "k_m", "f_max")
NON_NEGATIVE = ("g", "tau_motor")
INITIAL = ("x0", "y0", "z0", "vx0", "vy0", "vz0", "phi0", "theta0", "psi0", "p0", "q0", "r0")
PARAMETERS = (*POSITIVE, *NON_NEGATIVE, "h_internal", *INITIAL)
STATES = ("Instantiated", "InitializationMode", "StepComplete", "Terminated", "Error")
SET_REAL_STATES = ("Instantiated", "InitializationMode", "StepComplete")

SPECIAL = [
    math.nan,
    math.inf,
    0.0,
    -0.0,
    5e-324,
    2.2250738585072014e-308,
    1e-300,
    1e-12,
    1e-5,
    0.01,
    1.0,
    1e15,
    1e20,
    1e300,
    1.7976931348623157e308,
]
SPECIAL += [-v for v in SPECIAL if v == v and v != 0.0]
VALUES = st.one_of(
    st.sampled_from(SPECIAL),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-100.0, 100.0),
)
PARAMETER_VALUES = st.one_of(VALUES, st.floats(1e-3, 10.0))
# Step sizes each guard refuses: huge (too many steps), non-finite, non-positive, off the grid.
BAD_STEPS = st.sampled_from([1e15, 1e20, 1e300, math.inf, math.nan, -0.01, 0.0, 5e-324, 0.0105])
H_VALUES = st.one_of(st.sampled_from([1e-5, 1e-4, 5e-4, 1e-3, 2e-3, 1e-2]), VALUES)


def parameter_ok(name: str, value: float) -> bool:
    """The FMU's range of each parameter (readme.md, "Errors")."""
    if not math.isfinite(value):
        return False
    if name in POSITIVE:
        return value > 0.0
    if name in NON_NEGATIVE:
        return value >= 0.0
    if name == "h_internal":
        return H_MIN_S <= value <= H_MAX_S
    if name == "theta0":
        return abs(value) <= math.pi / 2
    return True


def predict_do_step(current: float, step: float, now: float, h: float) -> tuple[set[str], int]:
    """What fmi2DoStep must answer: the allowed outcomes ("ok" or the start of an error
    message) and the number of internal steps if it runs. Outcomes within round-off of a
    tolerance allow either answer."""
    if not math.isfinite(current):
        return {"currentCommunicationPoint must be finite"}, 0
    if not math.isfinite(step):
        return {"communicationStepSize must be finite"}, 0
    if not step > 0.0:
        return {"communicationStepSize must be > 0"}, 0
    n = float(np.floor(step / h + 0.5))
    if not n <= STEP_LIMIT:
        return {f"communicationStepSize {step:.10g} needs"}, 0
    grid_error, grid_tolerance = abs(n * h - step), STEP_TOLERANCE * max(1.0, step)
    off_grid = f"communicationStepSize {step:.17g} is not a multiple of h_internal"
    if n < 1.0:
        return {off_grid}, 0
    if math.isclose(grid_error, grid_tolerance, rel_tol=1e-6):
        return {off_grid, "ok"}, int(n)
    if grid_error > grid_tolerance:
        return {off_grid}, 0
    time_error = abs(current - now)
    time_tolerance = STEP_TOLERANCE * max(1.0, abs(now)) + 0.01 * h
    wrong_time = "expected currentCommunicationPoint"
    if math.isclose(time_error, time_tolerance, rel_tol=1e-6):
        return {wrong_time, "ok"}, int(n)
    return ({wrong_time}, 0) if time_error > time_tolerance else ({"ok"}, int(n))


TRANSITIONS = st.one_of(
    st.sampled_from(
        [("enter_initialization_mode",), ("exit_initialization_mode",), ("terminate",), ("reset",)]
    ),
    st.tuples(
        st.just("setup_experiment"),
        VALUES,
        st.one_of(st.none(), VALUES),
        st.one_of(st.none(), VALUES),
    ),
)
OTHER_CALLS = st.one_of(
    st.tuples(st.just("set_debug_logging"), st.booleans()),
    st.tuples(st.just("call_an_unsupported_function"), st.sampled_from(UNSUPPORTED_FUNCTIONS)),
    st.tuples(st.just("call_with_a_null_instance"), st.sampled_from(list(STATUS_FUNCTIONS))),
    st.tuples(
        st.just("set_what_cannot_be_set"),
        st.one_of(st.sampled_from(["x", "U1", "az"]), st.integers(55, 2**32 - 1)),
    ),
)


class FmuMachine(RuleBasedStateMachine):
    """One instance under fuzz, a witness instance beside it, and the model of both."""

    library: Fmi2Library
    variables: FmuVariables

    def __init__(self) -> None:
        super().__init__()
        self.fmu = LiveInstance(self.library, self.variables.guid, "fuzzed")
        self.state, self.start, self.steps, self.h = "Instantiated", 0.0, 0, H_DEFAULT_S
        self.witness = LiveInstance(self.library, self.variables.guid, "witness")
        self.witness.initialise(self._witness_setup())
        self.witness_steps = 0
        self.outputs = list(self.variables.outputs.values())
        self.seen = 0  # messages of self.fmu already checked

    # ---- the model's bookkeeping -------------------------------------------------------------
    def _witness_setup(self) -> dict[int, float]:
        ref = self.variables.reference
        return {ref("f1"): 3.0, ref("f3"): 3.9, ref("Fx"): 0.2, ref("p0"): 0.4, ref("theta0"): 1.0}

    def _now(self) -> float:
        return self.start + float(self.steps) * self.h  # the FMU's t = t_start + n h

    def _expect(self, function: str, status: int, outcomes: set[str], allowed: tuple[str, ...]):
        """Check a status and what was logged with it against the model; True when OK."""
        new_messages, self.seen = self.fmu.messages[self.seen :], len(self.fmu.messages)
        if self.state not in allowed:
            outcomes = {
                f"{function} is not allowed in state {self.state} (allowed: {', '.join(allowed)})"
            }
        if status == FMI2_OK:
            assert "ok" in outcomes and not new_messages, (function, outcomes, new_messages)
            return True
        assert status == FMI2_ERROR, (function, status)
        assert len(new_messages) == 1 and new_messages[0][0] == FMI2_ERROR, new_messages
        message = new_messages[0][1]
        assert any(message.startswith(o) for o in outcomes if o != "ok") or (
            "ok" in outcomes and "became non-finite" in message
        ), (function, outcomes, message)
        self.state = "Error"
        return False

    # ---- rules ---------------------------------------------------------------------------
    @initialize(start=st.sampled_from(STATES[:3]))
    def begin_in(self, start) -> None:
        """Start in any of the first three states (most errors end in the Error state; this and
        `restart` bring the fuzz back to where a simulation runs)."""
        if start == "StepComplete":
            self.restart(0.0)
        elif start == "InitializationMode":
            assert self.fmu("fmi2EnterInitializationMode") == FMI2_OK
            self.state = "InitializationMode"

    @rule(start_s=st.one_of(st.just(0.0), st.floats(-1e3, 1e3)))
    def restart(self, start_s) -> None:
        """fmi2Reset, then a valid setup and initialisation: the instance runs at start_s."""
        assert self.fmu("fmi2Reset") == FMI2_OK
        assert self.fmu("fmi2SetupExperiment", 0, 0.0, start_s, 0, 0.0) == FMI2_OK
        assert self.fmu("fmi2EnterInitializationMode") == FMI2_OK
        assert self.fmu("fmi2ExitInitializationMode") == FMI2_OK
        self.state, self.start, self.steps, self.h = "StepComplete", start_s, 0, H_DEFAULT_S

    def setup_experiment(self, start, tolerance, stop) -> None:
        status = self.fmu(
            "fmi2SetupExperiment",
            tolerance is not None,
            0.0 if tolerance is None else tolerance,
            start,
            stop is not None,
            0.0 if stop is None else stop,
        )
        if not math.isfinite(start):
            outcome = "startTime must be finite"
        elif tolerance is not None and not (math.isfinite(tolerance) and tolerance > 0.0):
            outcome = "tolerance must be finite and > 0"
        elif stop is not None and not (math.isfinite(stop) and stop >= start):
            outcome = "stopTime must be finite and >= startTime"
        else:
            outcome = "ok"
        if self._expect("fmi2SetupExperiment", status, {outcome}, ("Instantiated",)):
            self.start = start

    @rule(name=st.sampled_from(PARAMETERS), value=PARAMETER_VALUES, h=H_VALUES)
    def set_parameter(self, name, value, h) -> None:
        value = h if name == "h_internal" else value
        status = self.fmu.set_real([self.variables.reference(name)], [value])
        if self.state == "StepComplete":
            outcome = f"fmi2SetReal of parameter {name} is not allowed in state StepComplete"
        else:
            outcome = "ok" if parameter_ok(name, value) else name
        if self._expect("fmi2SetReal", status, {outcome}, SET_REAL_STATES) and name == "h_internal":
            self.h = value

    @rule(name=st.sampled_from(INPUTS), value=st.one_of(VALUES, st.floats(0.0, 7.0)))
    def set_input(self, name, value) -> None:
        status = self.fmu.set_real([self.variables.reference(name)], [value])
        outcome = "ok" if math.isfinite(value) else f"input {name} must be finite"
        self._expect("fmi2SetReal", status, {outcome}, SET_REAL_STATES)

    def set_what_cannot_be_set(self, reference) -> None:
        vr = self.variables.reference(reference) if isinstance(reference, str) else reference
        status = self.fmu.set_real([vr], [1.0])
        self._expect("fmi2SetReal", status, {"Set Float64"}, SET_REAL_STATES)

    def enter_initialization_mode(self) -> None:
        status = self.fmu("fmi2EnterInitializationMode")
        if self._expect("fmi2EnterInitializationMode", status, {"ok"}, ("Instantiated",)):
            self.state = "InitializationMode"

    def exit_initialization_mode(self) -> None:
        status = self.fmu("fmi2ExitInitializationMode")
        # Parameters are checked when set; huge initial rates may still overflow an output.
        outcomes = {"ok", "state", "output"}
        if self._expect("fmi2ExitInitializationMode", status, outcomes, ("InitializationMode",)):
            self.state, self.steps = "StepComplete", 0

    @rule(
        current=st.one_of(
            st.just("now"),
            st.sampled_from(["now", "+h", "-h/2", "+tiny"]),
            VALUES.map(lambda v: ("raw", v)),
        ),
        step=st.one_of(
            st.integers(1, 50).map(lambda k: ("grid", k)),
            st.sampled_from([("grid", 1), ("grid", 10), ("grid", 1000), ("grid", 10_000)]),
            BAD_STEPS.map(lambda v: ("raw", v)),
            VALUES.map(lambda v: ("raw", v)),
        ),
        recover=st.booleans(),
    )
    def do_step(self, current, step, recover) -> None:
        if recover and self.state == "Error":
            self.restart(0.0)  # else nearly every step after the first error would be refused
        now, h = self._now(), self.h
        offsets = {"now": 0.0, "+h": h, "-h/2": -0.5 * h, "+tiny": 1e-3 * h}
        current_s = now + offsets[current] if isinstance(current, str) else current[1]
        step_s = step[1] * h if step[0] == "grid" else step[1]
        outcomes, n = predict_do_step(current_s, step_s, now, h)
        if "ok" in outcomes and n > MOST_STEPS_FUZZED and self.state == "StepComplete":
            return  # legal but long: the step limit has its own test
        status = self.fmu("fmi2DoStep", current_s, step_s, 1)
        if self._expect("fmi2DoStep", status, outcomes, ("StepComplete",)):
            self.steps += n

    def terminate(self) -> None:
        status = self.fmu("fmi2Terminate")
        if self._expect("fmi2Terminate", status, {"ok"}, ("StepComplete", "Error")):
            self.state = "Terminated"

    def reset(self) -> None:
        assert self.fmu("fmi2Reset") == FMI2_OK
        self.state, self.start, self.steps, self.h = "Instantiated", 0.0, 0, H_DEFAULT_S

    def set_debug_logging(self, on) -> None:
        assert self.fmu("fmi2SetDebugLogging", on, 0, None) == FMI2_OK

    def call_an_unsupported_function(self, name) -> None:
        status = self.fmu(name, *null_arguments(name))
        self._expect(name, status, {f"{name} is not supported"}, STATES)

    def call_with_a_null_instance(self, name) -> None:
        count = len(self.fmu.messages)
        assert self.library.call(name, None, *null_arguments(name)) == FMI2_ERROR
        assert len(self.fmu.messages) == count  # nothing reached the live instance

    @rule(call=TRANSITIONS)
    def transition(self, call) -> None:
        """setup, enter or exit initialisation, terminate, reset: in any state."""
        getattr(self, call[0])(*call[1:])

    @rule(call=OTHER_CALLS)
    def other_call(self, call) -> None:
        """Debug logging, an unsupported function, a NULL instance, an unsettable variable."""
        getattr(self, call[0])(*call[1:])

    # ---- what holds after every rule -------------------------------------------------------
    @invariant()
    def time_is_what_was_integrated(self) -> None:
        assert self.fmu.last_successful_time() == self._now()

    @invariant()
    def outputs_are_readable_and_finite_outside_the_error_state(self) -> None:
        status, values = self.fmu.get_real(self.outputs)
        assert status == FMI2_OK
        if self.state != "Error":
            assert all(math.isfinite(v) for v in values), values

    @invariant()
    def the_witness_steps_on(self) -> None:
        assert self.witness("fmi2DoStep", self.witness_steps * 0.01, 0.01, 1) == FMI2_OK
        self.witness_steps += 1

    def teardown(self) -> None:
        _, witnessed = self.witness.get_real(self.outputs)
        self.fmu.free()
        self.witness.free()
        alone = LiveInstance(self.library, self.variables.guid, "alone")
        try:
            alone.initialise(self._witness_setup())
            for k in range(self.witness_steps):
                assert alone("fmi2DoStep", k * 0.01, 0.01, 1) == FMI2_OK
            assert alone.get_real(self.outputs)[1] == witnessed
        finally:
            alone.free()


def test_random_call_sequences_never_crash_and_answer_as_documented(
    fmu_library: Fmi2Library, fmu_variables: FmuVariables, tmp_path: Path
) -> None:
    machine = type(
        "QuadrotorFmuMachine", (FmuMachine,), {"library": fmu_library, "variables": fmu_variables}
    )
    # Hypothesis caches what it learns in ./.hypothesis even with no database: keep it out of here.
    set_hypothesis_home_dir(tmp_path / "hypothesis")
    try:
        run_state_machine_as_test(machine, settings=SETTINGS)
    finally:
        set_hypothesis_home_dir(None)
