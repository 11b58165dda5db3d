"""FMI 3.0 behind the Plant (an FmiAdapter): fmpy's FMU3Slave instantiated for Co-Simulation
without Event Mode, early return or intermediate update; fmi3EnterInitializationMode with the
experiment, fmi3SetFloat64/GetFloat64 with nValues, fmi3DoStep's reports."""

from __future__ import annotations

import ctypes
import os
from pathlib import Path
from typing import Any

import fmpy
from fmpy.fmi3 import FMU3Slave, fmi3IntermediateUpdateCallback, fmi3LogMessageCallback

from quadcosim.fmu.fmi_adapter import FmiAdapter, StepFunction, StepFunctions
from quadcosim.fmu.plant_errors import FMI_ERROR, FMI_WARNING, PlantError

TERMINATE_MESSAGE = "the FMU asked to terminate the simulation (terminateSimulation = true)"


class Fmi3Adapter(FmiAdapter):
    """An FMI 3.0 Co-Simulation instance. A refused instantiation raises PlantLoadError with
    the FMU's message; a step after which the FMU asks to terminate, PlantError."""

    FMI_VERSION = "3.0"
    PLATFORM_FOLDER = fmpy.platform_tuple
    RESET_FUNCTION = "fmi3Reset"
    STEP_FUNCTIONS = ("fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64")

    def _load_slave(self) -> FMU3Slave:
        return FMU3Slave(
            guid=self.guid,
            unzipDirectory=self.unzip_dir,
            modelIdentifier=self.model_identifier,
            instanceName=self.instance_name,
        )

    def _instantiate(self, slave: FMU3Slave) -> None:
        # Kept alive while the FMU may log. FMI 3.0 passes the message as text, not as a printf
        # format, so it is kept as it is.
        self._logger = fmi3LogMessageCallback(self._log_message)
        resources = f"{Path(self.unzip_dir).absolute() / 'resources'}{os.sep}"
        component = slave.fmi3InstantiateCoSimulation(
            self.instance_name.encode("utf-8"),
            self.guid.encode("utf-8"),
            resources.encode("utf-8"),
            False,  # visible
            False,  # loggingOn
            False,  # eventModeUsed
            False,  # earlyReturnAllowed
            None,  # requiredIntermediateVariables
            0,
            None,  # instanceEnvironment
            self._logger,
            fmi3IntermediateUpdateCallback(),
        )
        if not component:
            raise PlantError("fmi3InstantiateCoSimulation", FMI_ERROR, 0.0, list(self.log))
        slave.component = component

    def _log_message(
        self, _env: object, _status: int, _category: bytes, message: bytes | None
    ) -> None:
        self.log.append((message or b"").decode("utf-8", "replace"))

    def _reinstantiate(self) -> None:
        self.free()  # the instance and fmpy's handle of the library, as a new FMU3Slave loads it
        self.slave = self._new_slave()

    def initialize(self, start_time_s: float) -> None:
        dll, component = self.slave.dll, self.slave.component
        self.check(
            "fmi3EnterInitializationMode",
            dll.fmi3EnterInitializationMode(component, False, 0.0, start_time_s, False, 0.0),
        )
        self.check("fmi3ExitInitializationMode", dll.fmi3ExitInitializationMode(component))

    def set_float64(self, refs: ctypes.Array[Any], values: ctypes.Array[Any]) -> None:
        n = len(refs)
        status = self.slave.dll.fmi3SetFloat64(self.slave.component, refs, n, values, n)
        self.check("fmi3SetFloat64", status)

    def get_float64(self, refs: ctypes.Array[Any], values: ctypes.Array[Any]) -> None:
        n = len(refs)
        status = self.slave.dll.fmi3GetFloat64(self.slave.component, refs, n, values, n)
        self.check("fmi3GetFloat64", status)

    def _in_fmi2_convention(
        self, set_values: StepFunction, do_step: StepFunction, get_values: StepFunction
    ) -> StepFunctions:
        """nValues after the values, and fmi3DoStep's Boolean and four reports (preallocated)
        in place of FMI 2.0's Boolean."""
        terminate = ctypes.c_bool()
        tail = (
            ctypes.c_bool(True),  # noSetFMUStatePriorToCurrentPoint
            ctypes.pointer(ctypes.c_bool()),  # eventHandlingNeeded
            ctypes.pointer(terminate),  # terminateSimulation
            ctypes.pointer(ctypes.c_bool()),  # earlyReturn
            ctypes.pointer(ctypes.c_double()),  # lastSuccessfulTime
        )
        log = self.log

        def set_float64(component: object, refs: object, n: object, values: object) -> int:
            return set_values(component, refs, n, values, n)

        def step(component: object, t: ctypes.c_double, step_size: object, _no_set: object) -> int:
            status = do_step(component, t, step_size, *tail)
            if terminate.value and status <= FMI_WARNING:
                raise PlantError("fmi3DoStep", status, t.value, [*log, TERMINATE_MESSAGE])
            return status

        def get_float64(component: object, refs: object, n: object, values: object) -> int:
            return get_values(component, refs, n, values, n)

        return set_float64, step, get_float64
