"""The plant the flight loop drives: one FMU instance, FMI 2.0 or 3.0 Co-Simulation, stepped at
a fixed communication step (Plant). What differs between the versions sits behind an adapter
(fmi_adapter.py: fmi2_adapter.py, fmi3_adapter.py), chosen once when the FMU is opened."""

from __future__ import annotations

import ctypes
import shutil
import weakref
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path

import numpy as np
from fmpy.fmi2 import fmi2Real, fmi2ValueReference

from quadcosim.contract import VehicleState
from quadcosim.errors import InputError
from quadcosim.fmu.build import ensure_fmu
from quadcosim.fmu.c_interface import CStepInterface, function_address
from quadcosim.fmu.description import GUID, INSTANTIATION_TOKEN
from quadcosim.fmu.fmi2_adapter import Fmi2Adapter
from quadcosim.fmu.fmi3_adapter import Fmi3Adapter
from quadcosim.fmu.fmi_adapter import FmiAdapter
from quadcosim.fmu.fmu_archive import unpack_fmu
from quadcosim.fmu.integration import DEFAULT_INTEGRATION_STEP_S
from quadcosim.fmu.interface import (
    INITIAL_STATE_NAMES,
    INPUT_NAMES,
    ROTOR_INPUT_NAMES,
    STATE_OUTPUT_NAMES,
    check_interface,
)
from quadcosim.fmu.plant_errors import (
    CLOSED_MESSAGE,
    FMI_ERROR,
    FMI_WARNING,
    PlantDiverged,
    PlantError,
    refusal,
)
from quadcosim.fmu.variables import FmuVariables, read_variables
from quadcosim.vehicle import VehicleParams

# Importers take the plant interface's names (fmu/interface.py: step_outputs() writes f1..f4 then
# Fx Fy Fz, each looked up by name through the mapping; state() reads STATE_OUTPUT_NAMES) and the
# Plant's errors (fmu/plant_errors.py) from here too.
__all__ = [
    "ADAPTERS", "CLOSED_MESSAGE", "INITIAL_STATE_NAMES", "INPUT_NAMES", "ROTOR_INPUT_NAMES",
    "STATE_OUTPUT_NAMES", "Plant", "PlantDiverged", "PlantError",
]  # fmt: skip

ADAPTERS: dict[str, type[FmiAdapter]] = {
    adapter.FMI_VERSION: adapter for adapter in (Fmi2Adapter, Fmi3Adapter)
}
"""The adapter of each fmiVersion the Plant drives: those check_interface accepts
(interface.FMI_VERSIONS)."""
LOG_CAPACITY = 64
DEFAULT_COMMUNICATION_STEP_S = 0.010
_TRUE_C = ctypes.c_int(1)  # fmi2DoStep's noSetFMUStatePriorToCurrentCommunicationPoint
HELD_STEPS_TOKENS = (GUID, INSTANTIATION_TOKEN)
"""The FMUs whose one doStep of n communication steps is bit for bit n doSteps (ours, FMI 2.0 and
3.0: model.c takes n fixed RK4 steps of h_internal, which read no time; step_outputs' steps)."""


class Plant:
    """One plant FMU instance (ours by default) stepped at a fixed communication step: the one
    plant interface the flight loop uses. `open()` / `close()` (or `with`), `reset(initial)`,
    `step(rotor thrusts, wind force)` or the cheaper `step_outputs()`, `state()`, `outputs()` /
    `output_names` / `get(name)`; a refused FMI call raises PlantError, a diverged step
    PlantDiverged.

    Frames: world x, y horizontal, z up; body FLU. The FMU integrates a unit quaternion; the
    state's euler_rad are its ZYX angles as principal values (phi, psi in (-pi, pi], theta in
    [-pi/2, pi/2]; the gimbal-lock convention is in the FMU's readme).
    The FMU may be FMI 2.0 or FMI 3.0 Co-Simulation: open() reads the version from its model
    description and picks that version's adapter (ADAPTERS); what a Plant does is the same.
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
        # Set by open(): the FMU's variables, its version's adapter, and what the per-step calls
        # use. These are all of a Plant's attributes, 29, for either FMI version: CPython 3.11
        # keeps at most 29 inline, where each load in the per-step path is cheaper (a test counts
        # them). Nothing is set on an instance that shadows a method either: that would make every
        # Plant's method lookups slower.
        self.variables: FmuVariables | None = None
        self._unpacked: weakref.finalize | None = None
        """Removes the unpacked FMU: at close(), or when the Plant is collected or the
        interpreter exits with it open (a worker process that ends without closing it)."""
        self._fmi: FmiAdapter | None = None
        # The per-step functions in FMI 2.0's convention (FmiAdapter.step_functions).
        self._set_real: Callable[..., int] | None = None
        self._do_step: Callable[..., int] | None = None
        self._get_real: Callable[..., int] | None = None
        self._function_names = Fmi2Adapter.STEP_FUNCTIONS  # what the three are called, for errors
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
        self._held_steps_c: dict[int, ctypes.c_double] | None = None
        """step_outputs' doStep sizes by step count for an FMU of HELD_STEPS_TOKENS, else None."""

    # ---- life cycle -------------------------------------------------------------------------
    def open(self) -> Plant:
        """Unpack and load the FMU (building ours first if needed) and instantiate it through its
        FMI version's adapter. An FMU that is not of the plant interface, of a version the Plant
        does not drive or without Co-Simulation raises InputError naming it (check_interface);
        an archive past its limits or with a member outside it, InputError (fmu_archive.py); a
        library that will not load or instantiate, PlantLoadError (fmu_binary.py). After a
        failure nothing is left open or unpacked and the working directory is as it was."""
        if self._fmi is not None:
            return self
        fmu_path = Path(self.fmu_path or ensure_fmu())
        interface = check_interface(fmu_path, self.variable_map)  # one line naming what is wrong
        variables = replace(read_variables(fmu_path), aliases=interface.names)
        unzip_dir = unpack_fmu(fmu_path)
        self._unpacked = weakref.finalize(self, shutil.rmtree, unzip_dir, ignore_errors=True)
        try:
            self.variables = variables
            adapter = ADAPTERS[interface.fmi_version]
            self._fmi = adapter(
                fmu_path,
                unzip_dir,
                variables.guid,
                interface.model_identifier,
                self.instance_name,
                self.log,
                self._check,
            )
            self._prepare_buffers(self._fmi)
        except BaseException:
            self.close()
            self.variables = None
            raise
        return self

    def close(self) -> None:
        """Free the instance and delete the extracted files; safe to call twice."""
        if self._fmi is not None:
            self._fmi.free()
            self._fmi = None
            self._component = ctypes.c_void_p(None)  # a step after close() fails, not crashes
            # and never reaches the library: a foreign FMU may not check for a NULL instance
            self._set_real = self._do_step = self._get_real = _refuse_closed
            self._initialized = False
        if self._unpacked is not None:
            self._unpacked()  # once: a finalizer runs at most once
            self._unpacked = None

    def __enter__(self) -> Plant:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def reset(self, initial: VehicleState | None = None, start_time_s: float = 0.0) -> VehicleState:
        """(Re)initialise with the parameters and an initial state (default: at rest, origin)."""
        fmi = self._require_open()
        if self._initialized:
            fmi.reset()  # an FMU that refuses is instantiated afresh: a new instance
            self._component = ctypes.c_void_p(fmi.component)
        initial = initial or VehicleState.hover_at(np.zeros(3))
        # Motor-lag states start at the hover thrust.
        hover_rotor_n = self.params.hover_thrust_n / len(ROTOR_INPUT_NAMES)
        values = {
            **self.params.fmu_parameters(),
            "h_internal": self.integration_step_s,
            **{name: hover_rotor_n for name in ROTOR_INPUT_NAMES},
            **dict(zip(INITIAL_STATE_NAMES, np.concatenate(initial), strict=True)),
        }
        # Only what the FMU has: ours has all; a foreign FMU may lack optional parameters (a
        # scenario that sets one it lacks was refused by the interface check).
        aliases = self._require_variables().aliases
        self._set_by_name({name: value for name, value in values.items() if name in aliases})
        fmi.initialize(start_time_s)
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
        self,
        rotor_thrusts_n: np.ndarray,
        external_force_n: np.ndarray | None = None,
        steps: int = 1,
        read: bool = True,
    ) -> np.ndarray:
        """As step(), returning the raw output vector (a view, `output_names` order); cheapest.
        steps > 1: as that many calls with these inputs, bit for bit, the outputs after the
        last; our FMU takes them in one doStep of steps * step_s (HELD_STEPS_TOKENS; a diverged
        step undoes the whole call, the error's times are the call's), another FMU in `steps`.
        read=False: the FMU's outputs are not read (the view keeps older values: a next call
        must read them before state())."""
        if steps != 1 and self._held_steps_c is None:
            for _ in range(steps):
                self.step_outputs(rotor_thrusts_n, external_force_n)
            return self._output_view
        inputs = self._input_view
        inputs[:4] = rotor_thrusts_n
        inputs[4:] = 0.0 if external_force_n is None else external_force_n
        component = self._component
        status = self._set_real(component, self._input_refs, self._n_inputs_c, self._input_buffer)
        if status:
            self._check(self._function_names[0], status)
        t = ctypes.c_double(self._start_time_s + self._steps * self.step_s)
        size = self._step_c if steps == 1 else self._held_step_c(steps)
        status = self._do_step(component, t, size, _TRUE_C)
        if status:
            self._check(self._function_names[1], status)
        self._steps += steps
        if read:
            status = self._get_real(
                component, self._output_refs, self._n_outputs_c, self._output_buffer
            )
            if status:
                self._check(self._function_names[2], status)
        return self._output_view

    def _held_step_c(self, steps: int) -> ctypes.c_double:
        """The doStep size of `steps` communication steps [s] (made once per count)."""
        sizes = self._held_steps_c
        size = sizes.get(steps)
        if size is None:
            size = sizes[steps] = ctypes.c_double(steps * self.step_s)
        return size

    def c_interface(self) -> CStepInterface:
        """This open, reset plant's step for compiled code (fmu/c_interface.py)."""
        fmi = self._require_open()
        names = fmi.STEP_FUNCTIONS
        set_real, do_step, get_real = (function_address(fmi.library, name) for name in names)
        return CStepInterface(
            fmi.component, set_real, do_step, get_real, fmi.FMI_VERSION == "3.0",
            self._input_refs, self._output_refs, self._input_buffer, self._output_buffer,
            self._state_index, self._start_time_s, self.step_s, lambda: self._steps,
            self._count_steps, self._check, names, lambda: self.time_s, lambda: list(self.log),
            lambda: self._fmi is fmi, self._held_steps_c is not None,
        )  # fmt: skip

    def _count_steps(self, steps: int) -> None:
        self._steps += steps

    # ---- reading ----------------------------------------------------------------------------
    @property
    def fmi_version(self) -> str | None:
        """The open FMU's FMI version, "2.0" or "3.0" (from its model description); None before
        open()."""
        return None if self.variables is None else self.variables.fmi_version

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
        fmi = self._require_open()
        ref = (fmi2ValueReference * 1)(self._reference(name))
        value = (fmi2Real * 1)()
        fmi.get_float64(ref, value)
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

    def _require_open(self) -> FmiAdapter:
        if self._fmi is None:
            raise RuntimeError("Plant is not open; call open() first")
        return self._fmi

    def _require_variables(self) -> FmuVariables:
        if self.variables is None:
            raise RuntimeError("Plant is not open; call open() first")
        return self.variables

    def _prepare_buffers(self, fmi: FmiAdapter) -> None:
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
        self._set_real, self._do_step, self._get_real = fmi.step_functions()
        self._function_names = fmi.STEP_FUNCTIONS
        self._component = ctypes.c_void_p(fmi.component)
        self._n_inputs_c = ctypes.c_size_t(len(input_refs))
        self._n_outputs_c = ctypes.c_size_t(len(output_refs))
        self._held_steps_c = {} if variables.guid in HELD_STEPS_TOKENS else None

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

    def _read_outputs(self) -> None:
        self._check(
            self._function_names[2],
            self._get_real(
                self._component, self._output_refs, self._n_outputs_c, self._output_buffer
            ),
        )

    def _set_by_name(self, values: dict[str, float]) -> None:
        refs = (fmi2ValueReference * len(values))(*(self._reference(n) for n in values))
        buffer = (fmi2Real * len(values))(*values.values())
        self._require_open().set_float64(refs, buffer)

    def _check(self, function: str, status: int) -> None:
        if status > FMI_WARNING:
            # Closed: the FMU refused the NULL instance and logged nothing.
            closed = self._component.value is None
            messages = [CLOSED_MESSAGE] if closed else list(self.log)
            raise refusal(function, status, self.time_s, messages)


def _refuse_closed(*_args: object) -> int:
    """The per-step functions of a closed Plant: Error, without calling the freed FMU."""
    return FMI_ERROR
