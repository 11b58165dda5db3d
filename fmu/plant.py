"""A thin, fast Python API over one instance of the Quadrotor FMU (fmpy's FMU2Slave underneath)."""

from __future__ import annotations

import ctypes
import shutil
from collections import deque
from collections.abc import Callable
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

from quadcosim.contract import VehicleState
from quadcosim.errors import InputError, QuadcosimError
from quadcosim.fmu.build import MODEL_IDENTIFIER, ensure_fmu
from quadcosim.fmu.integration import DEFAULT_INTEGRATION_STEP_S
from quadcosim.fmu.variables import FmuVariables, read_variables
from quadcosim.vehicle import VehicleParams

ROTOR_INPUT_NAMES = ("f1", "f2", "f3", "f4")
# The inputs in the FMU's order: step_outputs() writes f1..f4 then Fx Fy Fz; open() checks that the
# FMU's model description declares exactly these inputs in this order.
INPUT_NAMES = (*ROTOR_INPUT_NAMES, "Fx", "Fy", "Fz")
INITIAL_STATE_NAMES = (
    "x0",
    "y0",
    "z0",
    "vx0",
    "vy0",
    "vz0",
    "phi0",
    "theta0",
    "psi0",
    "p0",
    "q0",
    "r0",
)
STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
FMI2_WARNING = 1
LOG_CAPACITY = 64
DEFAULT_COMMUNICATION_STEP_S = 0.010
CLOSED_MESSAGE = "the Plant is closed: the FMU refused the NULL instance"


class PlantError(QuadcosimError, RuntimeError):
    """An FMI call returned Discard, Error or Fatal; carries the function, status and FMU log."""

    def __init__(self, function: str, status: int, time_s: float, messages: list[str]) -> None:
        self.function = function
        self.status = status
        self.time_s = time_s
        self.messages = messages
        name = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        detail = messages[-1] if messages else "no message logged"
        super().__init__(f"{function} returned fmi2{name} at t = {time_s:.6g} s: {detail}")


class PlantDiverged(PlantError):
    """The FMU refused a step because a state or output became non-finite (it keeps the last
    good state): the flight has diverged, not failed."""


NON_FINITE_MARK = "became non-finite"
"""How the FMU's log says a step diverged (model.c)."""


class Plant:
    """One Quadrotor FMU instance stepped at a fixed communication step.

    Frames: world x, y horizontal, z up; body FLU. The FMU integrates a unit quaternion; the
    state's euler_rad are its ZYX angles as principal values (phi, psi in (-pi, pi], theta in
    [-pi/2, pi/2]; the gimbal-lock convention is in the FMU's readme).
    Create, then `open()` (extracts and loads the FMU), `reset(initial_state)`, then `step()`.
    """

    def __init__(
        self,
        params: VehicleParams | None = None,
        *,
        fmu_path: Path | str | None = None,
        step_s: float = DEFAULT_COMMUNICATION_STEP_S,
        integration_step_s: float = DEFAULT_INTEGRATION_STEP_S,
        instance_name: str = "quadrotor",
    ) -> None:
        if not step_s > 0.0:
            raise InputError(f"Plant.step_s must be > 0, got {step_s!r}")
        self.params = params or VehicleParams()
        self.fmu_path = Path(fmu_path) if fmu_path is not None else None
        self.step_s = step_s
        self.integration_step_s = integration_step_s
        self.instance_name = instance_name
        self.log: deque[str] = deque(maxlen=LOG_CAPACITY)
        self._initialized = False
        self._steps = 0
        self._start_time_s = 0.0
        # Set by open(): the FMU's variables, the instance, and what the per-step calls use.
        self.variables: FmuVariables | None = None
        self._unzip_dir: str | None = None
        self._slave: FMU2Slave | None = None
        self._callbacks: fmi2CallbackFunctions | None = None  # kept alive while the FMU may log
        self._library: ctypes.CDLL | None = None  # own handle: prototypes without argtypes
        self._set_real: Callable[..., int] | None = None
        self._do_step: Callable[..., int] | None = None
        self._get_real: Callable[..., int] | None = None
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
        self._true_c = ctypes.c_int(1)

    # ---- life cycle -------------------------------------------------------------------------
    def open(self) -> Plant:
        """Extract and load the FMU (building it first if needed) and instantiate it."""
        if self._slave is not None:
            return self
        fmu_path = self.fmu_path or ensure_fmu()
        variables = read_variables(Path(fmu_path))
        if tuple(variables.inputs) != INPUT_NAMES:
            raise InputError(
                f"{fmu_path} has the inputs {', '.join(variables.inputs)}; "
                f"the Plant drives {', '.join(INPUT_NAMES)}, in this order"
            )
        self.variables = variables
        self._unzip_dir = extract(str(fmu_path))
        library_path = _library_path(self._unzip_dir)
        self._slave = FMU2Slave(
            guid=variables.guid,
            unzipDirectory=self._unzip_dir,
            modelIdentifier=MODEL_IDENTIFIER,
            instanceName=self.instance_name,
            libraryPath=str(library_path),
        )
        self._callbacks = self._make_callbacks()
        self._slave.instantiate(callbacks=self._callbacks, loggingOn=False)
        self._prepare_buffers(library_path)
        return self

    def close(self) -> None:
        """Free the instance and delete the extracted files; safe to call twice."""
        if self._slave is not None:
            self._slave.freeInstance()
            self._slave = None
            self._component = ctypes.c_void_p(None)  # a step after close() fails, not crashes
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
            self._check("fmi2Reset", slave.dll.fmi2Reset(slave.component))
        initial = initial or VehicleState.hover_at(np.zeros(3))
        # Motor-lag states start at the hover thrust.
        hover_rotor_n = self.params.hover_thrust_n / len(ROTOR_INPUT_NAMES)
        values = {
            **self.params.fmu_parameters(),
            "h_internal": self.integration_step_s,
            **{name: hover_rotor_n for name in ROTOR_INPUT_NAMES},
            **dict(zip(INITIAL_STATE_NAMES, _state_vector(initial), strict=True)),
        }
        self._set_by_name(values)
        self._check(
            "fmi2SetupExperiment",
            slave.dll.fmi2SetupExperiment(slave.component, 0, 0.0, start_time_s, 0, 0.0),
        )
        self._check(
            "fmi2EnterInitializationMode", slave.dll.fmi2EnterInitializationMode(slave.component)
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
            self._check("fmi2SetReal", status)
        t = ctypes.c_double(self._start_time_s + self._steps * self.step_s)
        status = self._do_step(component, t, self._step_c, self._true_c)
        if status:
            self._check("fmi2DoStep", status)
        self._steps += 1
        status = self._get_real(
            component, self._output_refs, self._n_outputs_c, self._output_buffer
        )
        if status:
            self._check("fmi2GetReal", status)
        return self._output_view

    # ---- reading ----------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return self._start_time_s + self._steps * self.step_s

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(self._require_variables().outputs)

    def outputs(self) -> np.ndarray:
        """Copy of all outputs at the current communication point, in `output_names` order."""
        return self._output_view.copy()

    def get(self, name: str) -> float:
        """Any variable (input, parameter or output) by its FMU name."""
        slave = self._require_open()
        ref = (fmi2ValueReference * 1)(self._require_variables().reference(name))
        value = (fmi2Real * 1)()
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
    def _require_open(self) -> FMU2Slave:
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

    def _prepare_buffers(self, library_path: Path) -> None:
        slave = self._require_open()
        variables = self._require_variables()
        inputs, outputs = variables.inputs, variables.outputs
        self._input_refs = (fmi2ValueReference * len(inputs))(*inputs.values())
        self._output_refs = (fmi2ValueReference * len(outputs))(*outputs.values())
        self._input_buffer = (fmi2Real * len(inputs))()
        self._output_buffer = (fmi2Real * len(outputs))()
        self._input_view = np.ctypeslib.as_array(self._input_buffer)
        self._output_view = np.ctypeslib.as_array(self._output_buffer)
        names = tuple(outputs)
        self._state_index = tuple(names.index(n) for n in ("x", "vx", "phi", "p"))
        # Per-step calls go through prototypes without argtypes, with every argument already a
        # ctypes object: ctypes then skips its per-argument conversion (~1 us of 4 per step).
        # fmpy set argtypes on its own handle's functions, so the library is opened a second time.
        library = ctypes.CDLL(str(library_path))
        functions = (library.fmi2SetReal, library.fmi2DoStep, library.fmi2GetReal)
        for function in functions:
            function.restype = ctypes.c_int
        self._set_real, self._do_step, self._get_real = functions
        self._library = library
        self._component = ctypes.c_void_p(slave.component)
        self._n_inputs_c = ctypes.c_size_t(len(inputs))
        self._n_outputs_c = ctypes.c_size_t(len(outputs))

    def _read_outputs(self) -> None:
        self._check(
            "fmi2GetReal",
            self._get_real(
                self._component, self._output_refs, self._n_outputs_c, self._output_buffer
            ),
        )

    def _set_by_name(self, values: dict[str, float]) -> None:
        slave = self._require_open()
        refs = (fmi2ValueReference * len(values))(*(self.variables.reference(n) for n in values))
        buffer = (fmi2Real * len(values))(*values.values())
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


def _library_path(unzip_dir: str) -> Path:
    """The FMU's shared library for this platform: binaries/<platform>/<identifier><suffix>."""
    binary = f"{MODEL_IDENTIFIER}{fmpy.sharedLibraryExtension}"
    return Path(unzip_dir).absolute() / "binaries" / fmpy.platform / binary


def _state_vector(state: VehicleState) -> np.ndarray:
    """x0..r0 in the FMU's order: position, velocity, Euler angles, body rates."""
    return np.concatenate(
        [state.position_m, state.velocity_m_s, state.euler_rad, state.body_rates_rad_s]
    )
