"""A thin, fast Python API over one instance of a plant FMU, FMI 2.0 or 3.0 Co-Simulation (fmpy's
FMU2Slave or FMU3Slave underneath)."""

from __future__ import annotations

import ctypes
import os
import shutil
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path

import fmpy
import numpy as np
from fmpy import extract
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Real,
    fmi2ValueReference,
)
from fmpy.fmi2 import defaultCallbacks as _fmpy_callbacks
from fmpy.fmi3 import FMU3Slave, fmi3IntermediateUpdateCallback, fmi3LogMessageCallback

from quadcosim.contract import VehicleState
from quadcosim.errors import InputError, QuadcosimError
from quadcosim.fmu.build import ensure_fmu
from quadcosim.fmu.integration import DEFAULT_INTEGRATION_STEP_S
from quadcosim.fmu.interface import (
    INITIAL_STATE_NAMES,
    INPUT_NAMES,
    ROTOR_INPUT_NAMES,
    STATE_OUTPUT_NAMES,
    check_interface,
)
from quadcosim.fmu.variables import FmuVariables, read_variables
from quadcosim.vehicle import VehicleParams

# The plant interface's names (fmu/interface.py): step_outputs() writes f1..f4 then Fx Fy Fz, each
# looked up by name through the mapping; state() reads STATE_OUTPUT_NAMES.
STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
FMI2_WARNING = 1  # fmi2Warning and fmi3Warning alike: a status above it is a failure
FMI2_ERROR = 3  # fmi2Error and fmi3Error alike
FMI_VERSIONS = ("2.0", "3.0")
"""The model-description fmiVersion values the Plant drives."""
FMI2_STEP_FUNCTIONS = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")
FMI3_STEP_FUNCTIONS = ("fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64")
"""The FMI functions of one step, in the order step_outputs() calls them."""
LOG_CAPACITY = 64
DEFAULT_COMMUNICATION_STEP_S = 0.010
CLOSED_MESSAGE = "the Plant is closed: the FMU refused the NULL instance"
_TRUE_C = ctypes.c_int(1)  # fmi2DoStep's noSetFMUStatePriorToCurrentCommunicationPoint


class PlantError(QuadcosimError, RuntimeError):
    """An FMI call returned Discard, Error or Fatal; carries the function, status and FMU log."""

    def __init__(self, function: str, status: int, time_s: float, messages: list[str]) -> None:
        self.function = function
        self.status = status
        self.time_s = time_s
        self.messages = messages
        name = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        detail = messages[-1] if messages else "no message logged"
        prefix = function[:4] if function.startswith(("fmi2", "fmi3")) else "fmi2"
        super().__init__(f"{function} returned {prefix}{name} at t = {time_s:.6g} s: {detail}")


class PlantDiverged(PlantError):
    """The FMU refused a step because a state or output became non-finite (it keeps the last
    good state): the flight has diverged, not failed."""


NON_FINITE_MARK = "became non-finite"
"""How the FMU's log says a step diverged (model.c)."""


class Plant:
    """One plant FMU instance (ours by default) stepped at a fixed communication step.

    Frames: world x, y horizontal, z up; body FLU. The FMU integrates a unit quaternion; the
    state's euler_rad are its ZYX angles as principal values (phi, psi in (-pi, pi], theta in
    [-pi/2, pi/2]; the gimbal-lock convention is in the FMU's readme).
    Create, then `open()` (extracts and loads the FMU), `reset(initial_state)`, then `step()`.
    The FMU may be FMI 2.0 or FMI 3.0 Co-Simulation: open() reads the version from its model
    description and drives it through that version's functions; what a Plant does is the same.
    It may be another tool's, of the plant interface (docs/plant-interface.md): `variables` maps
    the interface's names to the FMU's (`{"x": "body.r[1]"}`), open() checks the FMU against the
    interface first (fmu/interface.py), and reset() sets only the parameters the FMU has.
    """

    def __init__(
        self,
        params: VehicleParams | None = None,
        *,
        fmu_path: Path | str | None = None,
        step_s: float = DEFAULT_COMMUNICATION_STEP_S,
        integration_step_s: float = DEFAULT_INTEGRATION_STEP_S,
        instance_name: str = "quadrotor",
        variables: Mapping[str, str] | None = None,
    ) -> None:
        if not step_s > 0.0:
            raise InputError(f"Plant.step_s must be > 0, got {step_s!r}")
        self.params = params or VehicleParams()
        self.fmu_path = Path(fmu_path) if fmu_path is not None else None
        self.step_s = step_s
        self.integration_step_s = integration_step_s
        self.instance_name = instance_name
        self.variable_map = dict(variables or {})
        """Plant-interface name -> the FMU's name (`[plant.variables]`); empty for ours."""
        self.log: deque[str] = deque(maxlen=LOG_CAPACITY)
        self._initialized = False
        self._steps = 0
        self._start_time_s = 0.0
        # Set by open(): the FMU's variables, the instance, and what the per-step calls use.
        # These are all of a Plant's attributes, 29, for either FMI version: CPython 3.11 keeps at
        # most 29 inline, where each load in the per-step path is cheaper (a test counts them).
        # Nothing is set on an instance that shadows a method either: that would make every
        # Plant's method lookups slower.
        self.variables: FmuVariables | None = None
        self._unzip_dir: str | None = None
        self._slave: FMU2Slave | FMU3Slave | None = None
        # Kept alive while the FMU may log: FMI 2.0's callback struct, or FMI 3.0's logger.
        self._callbacks: fmi2CallbackFunctions | object | None = None
        # The per-step functions, from the library's own second handle (which they keep alive):
        # prototypes without argtypes.
        self._set_real: Callable[..., int] | None = None
        self._do_step: Callable[..., int] | None = None
        self._get_real: Callable[..., int] | None = None
        self._function_names = FMI2_STEP_FUNCTIONS  # what the three are called, for errors
        self._component = ctypes.c_void_p(None)  # NULL until open(): the FMU then returns Error
        self._input_refs: ctypes.Array[fmi2ValueReference] | None = None
        self._output_refs: ctypes.Array[fmi2ValueReference] | None = None
        self._input_buffer: ctypes.Array[fmi2Real] | None = None
        self._output_buffer: ctypes.Array[fmi2Real] | None = None
        self._input_view: np.ndarray | None = None  # numpy views of the two buffers
        self._output_view: np.ndarray | None = None
        self._n_inputs_c = ctypes.c_size_t(0)
        self._n_outputs_c = ctypes.c_size_t(0)
        self._state_index: tuple[int, ...] = ()  # output index of x, vx, phi, p
        self._step_c = ctypes.c_double(step_s)

    # ---- life cycle -------------------------------------------------------------------------
    def open(self) -> Plant:
        """Extract and load the FMU (building it first if needed) and instantiate it."""
        if self._slave is not None:
            return self
        fmu_path = self.fmu_path or ensure_fmu()
        interface = check_interface(fmu_path, self.variable_map)  # one line naming what is wrong
        variables = read_variables(Path(fmu_path))
        if variables.fmi_version not in FMI_VERSIONS:
            raise InputError(
                f"{fmu_path} is an FMI {variables.fmi_version} FMU; the Plant drives FMI "
                f"{' and '.join(FMI_VERSIONS)}"
            )
        if variables.model_identifier is None:
            raise InputError(f"{fmu_path} has no Co-Simulation interface; the Plant steps one")
        self.variables = replace(variables, aliases=interface.names)
        self._unzip_dir = extract(str(fmu_path))
        library_path = _library_path(self._unzip_dir, variables)
        if self._fmi3:
            self._open_fmi3(variables)
        else:
            self._slave = FMU2Slave(
                guid=variables.guid,
                unzipDirectory=self._unzip_dir,
                modelIdentifier=variables.model_identifier,
                instanceName=self.instance_name,
                libraryPath=str(library_path),
            )
            self._callbacks = self._make_callbacks()
            self._slave.instantiate(callbacks=self._callbacks, loggingOn=False)
        self._prepare_buffers(library_path)
        return self

    def _open_fmi3(self, variables: FmuVariables) -> None:
        """Load and instantiate an FMI 3.0 FMU: Co-Simulation without Event Mode, early return or
        intermediate update; a refusal raises PlantError with the FMU's message."""
        slave = FMU3Slave(
            guid=variables.guid,
            unzipDirectory=self._unzip_dir,
            modelIdentifier=variables.model_identifier,
            instanceName=self.instance_name,
        )
        self._slave = slave
        self._callbacks = self._make_logger3()
        resources = f"{Path(self._unzip_dir).absolute() / 'resources'}{os.sep}"
        component = slave.fmi3InstantiateCoSimulation(
            self.instance_name.encode("utf-8"),
            variables.guid.encode("utf-8"),
            resources.encode("utf-8"),
            False,
            False,
            False,
            False,
            None,
            0,
            None,
            self._callbacks,
            fmi3IntermediateUpdateCallback(),
        )
        if not component:
            slave.freeLibrary()
            self._slave = None
            raise PlantError("fmi3InstantiateCoSimulation", 3, 0.0, list(self.log))
        slave.component = component

    def _reinstantiate(self) -> FMU2Slave | FMU3Slave:
        """A new instance in place of the old, for an FMU that refuses fmi2Reset/fmi3Reset (as
        PythonFMU's FMI 2.0 FMUs may): the parameters are then set again on the fresh one."""
        slave = self._require_open()
        variables = self._require_variables()
        if self._fmi3:
            slave.fmi3FreeInstance(slave.component)
            slave.freeLibrary()
            self._open_fmi3(variables)
        else:
            slave.fmi2FreeInstance(slave.component)
            slave.instantiate(callbacks=self._callbacks, loggingOn=False)
        slave = self._require_open()
        self._component = ctypes.c_void_p(slave.component)
        self._initialized = False
        return slave

    def close(self) -> None:
        """Free the instance and delete the extracted files; safe to call twice."""
        if self._slave is not None:
            self._slave.freeInstance()
            self._slave = None
            self._component = ctypes.c_void_p(None)  # a step after close() fails, not crashes
            # and never reaches the library: a foreign FMU may not check for a NULL instance
            self._set_real = self._do_step = self._get_real = _refuse_closed
            self._initialized = False
        if self._unzip_dir is not None:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            self._unzip_dir = None

    def __enter__(self) -> Plant:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def reset(self, initial: VehicleState | None = None, start_time_s: float = 0.0) -> VehicleState:
        """(Re)initialise with the parameters and an initial state (default: at rest, origin)."""
        slave = self._require_open()
        if self._initialized:
            reset = "fmi3Reset" if self._fmi3 else "fmi2Reset"
            if getattr(slave.dll, reset)(slave.component) > FMI2_WARNING:
                slave = self._reinstantiate()
        initial = initial or VehicleState.hover_at(np.zeros(3))
        # Motor-lag states start at the hover thrust.
        hover_rotor_n = self.params.hover_thrust_n / len(ROTOR_INPUT_NAMES)
        values = {
            **self.params.fmu_parameters(),
            "h_internal": self.integration_step_s,
            **{name: hover_rotor_n for name in ROTOR_INPUT_NAMES},
            **dict(zip(INITIAL_STATE_NAMES, _state_vector(initial), strict=True)),
        }
        # Only what the FMU has: ours has all; a foreign FMU may lack optional parameters (a
        # scenario that sets one it lacks was refused by the interface check).
        aliases = self._require_variables().aliases
        self._set_by_name({name: value for name, value in values.items() if name in aliases})
        if self._fmi3:
            self._check(
                "fmi3EnterInitializationMode",
                slave.dll.fmi3EnterInitializationMode(
                    slave.component, False, 0.0, start_time_s, False, 0.0
                ),
            )
            self._check(
                "fmi3ExitInitializationMode", slave.dll.fmi3ExitInitializationMode(slave.component)
            )
        else:
            self._check(
                "fmi2SetupExperiment",
                slave.dll.fmi2SetupExperiment(slave.component, 0, 0.0, start_time_s, 0, 0.0),
            )
            self._check(
                "fmi2EnterInitializationMode",
                slave.dll.fmi2EnterInitializationMode(slave.component),
            )
            self._check(
                "fmi2ExitInitializationMode", slave.dll.fmi2ExitInitializationMode(slave.component)
            )
        self._initialized = True
        self._steps = 0
        self._start_time_s = start_time_s
        self._read_outputs()
        return self.state()

    # ---- stepping ---------------------------------------------------------------------------
    def step(
        self, rotor_thrusts_n: np.ndarray, external_force_n: np.ndarray | None = None
    ) -> VehicleState:
        """Apply f1..f4 [N] and the world-frame force [N] (held over the step), advance one step."""
        self.step_outputs(rotor_thrusts_n, external_force_n)
        return self.state()

    def step_outputs(
        self, rotor_thrusts_n: np.ndarray, external_force_n: np.ndarray | None = None
    ) -> np.ndarray:
        """As step(), returning the raw output vector (a view, `output_names` order); cheapest."""
        inputs = self._input_view
        inputs[:4] = rotor_thrusts_n
        inputs[4:] = 0.0 if external_force_n is None else external_force_n
        component = self._component
        status = self._set_real(component, self._input_refs, self._n_inputs_c, self._input_buffer)
        if status:
            self._check(self._function_names[0], status)
        t = ctypes.c_double(self._start_time_s + self._steps * self.step_s)
        status = self._do_step(component, t, self._step_c, _TRUE_C)
        if status:
            self._check(self._function_names[1], status)
        self._steps += 1
        status = self._get_real(
            component, self._output_refs, self._n_outputs_c, self._output_buffer
        )
        if status:
            self._check(self._function_names[2], status)
        return self._output_view

    # ---- reading ----------------------------------------------------------------------------
    @property
    def fmi_version(self) -> str | None:
        """The open FMU's FMI version, "2.0" or "3.0" (from its model description); None before
        open()."""
        return None if self.variables is None else self.variables.fmi_version

    @property
    def _fmi3(self) -> bool:
        return self.variables is not None and self.variables.fmi_version == "3.0"

    @property
    def time_s(self) -> float:
        return self._start_time_s + self._steps * self.step_s

    @property
    def output_names(self) -> tuple[str, ...]:
        """The outputs in the order of step_outputs() and outputs(): the FMU's, for ours."""
        return self._output_order(self._require_variables())

    def outputs(self) -> np.ndarray:
        """Copy of all outputs at the current communication point, in `output_names` order."""
        return self._output_view.copy()

    def get(self, name: str) -> float:
        """Any variable (input, parameter or output) by its FMU name."""
        slave = self._require_open()
        ref = (fmi2ValueReference * 1)(self._reference(name))
        value = (fmi2Real * 1)()
        if self._fmi3:
            status = slave.dll.fmi3GetFloat64(slave.component, ref, 1, value, 1)
            self._check("fmi3GetFloat64", status)
        else:
            self._check("fmi2GetReal", slave.dll.fmi2GetReal(slave.component, ref, 1, value))
        return float(value[0])

    def state(self) -> VehicleState:
        """The current state as the controller contract's VehicleState."""
        out = self._output_view.copy()
        i = self._state_index
        return VehicleState(
            out[i[0] : i[0] + 3], out[i[1] : i[1] + 3], out[i[2] : i[2] + 3], out[i[3] : i[3] + 3]
        )

    # ---- internals --------------------------------------------------------------------------
    def _reference(self, name: str) -> int:
        """The value reference of a variable the Plant uses, by name: its inputs, the outputs
        state() reads, the parameters reset() sets, and get(). Every name goes through here and
        is looked up in the FMU's model description, so a mapping from these names to a foreign
        FMU's own is one change in this one place."""
        return self._require_variables().reference(name)

    def _require_open(self) -> FMU2Slave | FMU3Slave:
        if self._slave is None:
            raise RuntimeError("Plant is not open; call open() first")
        return self._slave

    def _require_variables(self) -> FmuVariables:
        if self.variables is None:
            raise RuntimeError("Plant is not open; call open() first")
        return self.variables

    def _make_callbacks(self) -> fmi2CallbackFunctions:
        """Callbacks whose logger appends to this Plant's own log.

        The FMU hands the logger a finished text as the format, '%' written '%%', and no
        variadic arguments, so this ctypes logger reads it directly. fmpy's addLoggerProxy is not
        used: it keeps one logger for the whole process, which would send every Plant's
        messages to the Plant opened last.
        """

        def log_message(
            _env: object, _name: bytes, status: int, _category: bytes, message: bytes
        ) -> None:
            self.log.append(message.decode("utf-8", "replace").replace("%%", "%"))

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(log_message)
        callbacks.allocateMemory = _fmpy_callbacks.allocateMemory
        callbacks.freeMemory = _fmpy_callbacks.freeMemory
        return callbacks

    def _make_logger3(self) -> object:
        """FMI 3.0's logger, appending to this Plant's own log. FMI 3.0 passes the message as
        text, not as a printf format, so it is kept as it is."""

        def log_message(_env: object, status: int, _category: bytes, message: bytes | None) -> None:
            self.log.append((message or b"").decode("utf-8", "replace"))

        return fmi3LogMessageCallback(log_message)

    def _prepare_buffers(self, library_path: Path) -> None:
        slave = self._require_open()
        variables = self._require_variables()
        # Inputs in the Plant's order (INPUT_NAMES, what step_outputs() writes), outputs in
        # `output_names` order (_output_order); each value reference looked up by name.
        outputs = self._output_order(variables)
        input_refs = [self._reference(name) for name in INPUT_NAMES]
        output_refs = [variables.outputs[name] for name in outputs]
        self._input_refs = (fmi2ValueReference * len(input_refs))(*input_refs)
        self._output_refs = (fmi2ValueReference * len(output_refs))(*output_refs)
        self._input_buffer = (fmi2Real * len(input_refs))()
        self._output_buffer = (fmi2Real * len(output_refs))()
        self._input_view = np.ctypeslib.as_array(self._input_buffer)
        self._output_view = np.ctypeslib.as_array(self._output_buffer)
        self._state_index = tuple(
            outputs.index(variables.aliases.get(name, name)) for name in STATE_OUTPUT_NAMES[0::3]
        )
        # Per-step calls go through prototypes without argtypes, with every argument already a
        # ctypes object: ctypes then skips its per-argument conversion (~1 us of 4 per step).
        # fmpy set argtypes on its own handle's functions, so the library is opened a second time
        # (the functions keep it loaded).
        library = ctypes.CDLL(str(library_path))
        names = FMI3_STEP_FUNCTIONS if self._fmi3 else FMI2_STEP_FUNCTIONS
        functions = [getattr(library, name) for name in names]
        for function in functions:
            function.restype = ctypes.c_int
        if self._fmi3:
            functions = self._fmi3_step_functions(*functions)
        self._set_real, self._do_step, self._get_real = functions
        self._function_names = names
        self._component = ctypes.c_void_p(slave.component)
        self._n_inputs_c = ctypes.c_size_t(len(input_refs))
        self._n_outputs_c = ctypes.c_size_t(len(output_refs))

    def _output_order(self, variables: FmuVariables) -> tuple[str, ...]:
        """`output_names`: the FMU's outputs in its order where position, velocity, angles and
        rates are each three adjacent outputs in VehicleState's order (ours), so state() slices
        them; else the twelve state outputs first, then the others in the FMU's order."""
        outputs = tuple(variables.outputs)
        refs = list(variables.outputs.values())
        positions = [refs.index(self._reference(name)) for name in STATE_OUTPUT_NAMES]
        starts = positions[0::3]
        if all(positions[3 * k : 3 * k + 3] == [p, p + 1, p + 2] for k, p in enumerate(starts)):
            return outputs
        first = tuple(outputs[i] for i in positions)
        return (*first, *(name for name in outputs if name not in first))

    def _fmi3_step_functions(
        self,
        set_float64: Callable[..., int],
        do_step: Callable[..., int],
        get_float64: Callable[..., int],
    ) -> tuple[Callable[..., int], ...]:
        """FMI 3.0's per-step functions called as step_outputs() calls FMI 2.0's: nValues after the
        values, and fmi3DoStep's Boolean and four reports; a step after which the FMU asks to
        terminate raises PlantError. One code path for both versions, nothing shadowed."""
        terminate = ctypes.c_bool()
        tail = (
            ctypes.c_bool(True),  # noSetFMUStatePriorToCurrentPoint
            ctypes.pointer(ctypes.c_bool()),  # eventHandlingNeeded
            ctypes.pointer(terminate),  # terminateSimulation
            ctypes.pointer(ctypes.c_bool()),  # earlyReturn
            ctypes.pointer(ctypes.c_double()),  # lastSuccessfulTime
        )

        def set_values(component: object, refs: object, n: object, values: object) -> int:
            return set_float64(component, refs, n, values, n)

        def step(component: object, t: object, step_size: object, _no_set: object) -> int:
            status = do_step(component, t, step_size, *tail)
            if terminate.value and status <= FMI2_WARNING:
                text = "the FMU asked to terminate the simulation (terminateSimulation = true)"
                raise PlantError("fmi3DoStep", status, self.time_s, [*self.log, text])
            return status

        def get_values(component: object, refs: object, n: object, values: object) -> int:
            return get_float64(component, refs, n, values, n)

        return set_values, step, get_values

    def _read_outputs(self) -> None:
        self._check(
            self._function_names[2],
            self._get_real(
                self._component, self._output_refs, self._n_outputs_c, self._output_buffer
            ),
        )

    def _set_by_name(self, values: dict[str, float]) -> None:
        slave = self._require_open()
        refs = (fmi2ValueReference * len(values))(*(self._reference(n) for n in values))
        buffer = (fmi2Real * len(values))(*values.values())
        if self._fmi3:
            status = slave.dll.fmi3SetFloat64(
                slave.component, refs, len(values), buffer, len(values)
            )
            self._check("fmi3SetFloat64", status)
        else:
            self._check(
                "fmi2SetReal", slave.dll.fmi2SetReal(slave.component, refs, len(values), buffer)
            )

    def _check(self, function: str, status: int) -> None:
        if status > FMI2_WARNING:
            if self._component.value is None:  # closed: the FMU refused NULL and logged nothing
                raise PlantError(function, status, self.time_s, [CLOSED_MESSAGE])
            messages = list(self.log)
            diverged = bool(messages) and NON_FINITE_MARK in messages[-1]
            raise (PlantDiverged if diverged else PlantError)(
                function, status, self.time_s, messages
            )


def _refuse_closed(*_args: object) -> int:
    """The per-step functions of a closed Plant: Error, without calling the freed FMU."""
    return FMI2_ERROR


def _library_path(unzip_dir: str, variables: FmuVariables) -> Path:
    """The FMU's shared library for this platform: binaries/<platform>/<identifier><suffix>, the
    platform being fmpy's FMI 2.0 name (linux64) or FMI 3.0 tuple (x86_64-linux)."""
    folder = fmpy.platform_tuple if variables.fmi_version == "3.0" else fmpy.platform
    binary = f"{variables.model_identifier}{fmpy.sharedLibraryExtension}"
    return Path(unzip_dir).absolute() / "binaries" / folder / binary


def _state_vector(state: VehicleState) -> np.ndarray:
    """x0..r0 in the FMU's order: position, velocity, Euler angles, body rates."""
    return np.concatenate(
        [state.position_m, state.velocity_m_s, state.euler_rad, state.body_rates_rad_s]
    )
