"""FMI 2.0 behind the Plant (an FmiAdapter): fmpy's FMU2Slave, fmi2SetupExperiment and the
initialization mode, fmi2SetReal/GetReal, and a logger that reads the FMU's finished texts."""

from __future__ import annotations

import ctypes
from collections import deque
from pathlib import Path
from typing import Any

import fmpy
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CoSimulation
from fmpy.fmi2 import defaultCallbacks as _fmpy_callbacks

from quadcosim.fmu.fmi_adapter import FmiAdapter, StepFunction, StepFunctions
from quadcosim.fmu.plant_errors import FMI_ERROR, PlantError


class Fmi2Adapter(FmiAdapter):
    """An FMI 2.0 Co-Simulation instance; its step functions are FMI 2.0's own, unwrapped."""

    FMI_VERSION = "2.0"
    PLATFORM_FOLDER = fmpy.platform
    RESET_FUNCTION = "fmi2Reset"
    STEP_FUNCTIONS = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")

    def _load_slave(self) -> FMU2Slave:
        return FMU2Slave(
            guid=self.guid,
            unzipDirectory=self.unzip_dir,
            modelIdentifier=self.model_identifier,
            instanceName=self.instance_name,
            libraryPath=str(self.library_path),
        )

    def _instantiate(self, slave: FMU2Slave) -> None:
        """fmi2Instantiate as fmpy's FMU2Slave.instantiate calls it, with our logger (kept alive
        by the slave while the FMU may log); a NULL instance is a PlantError with the FMU's
        message."""
        slave.callbacks = slave.callbacks or _logging_callbacks(self.log)
        resources = Path(self.unzip_dir, "resources").absolute().as_uri()
        slave.component = slave.fmi2Instantiate(
            self.instance_name.encode("utf-8"),
            fmi2CoSimulation,
            self.guid.encode("utf-8"),
            resources.encode("utf-8"),
            ctypes.byref(slave.callbacks),
            False,  # visible
            False,  # loggingOn
        )
        if not slave.component:
            raise PlantError("fmi2Instantiate", FMI_ERROR, 0.0, list(self.log))

    def _reinstantiate(self) -> None:
        self.slave.fmi2FreeInstance(self.slave.component)
        self._instantiate(self.slave)

    def initialize(self, start_time_s: float) -> None:
        dll, component = self.slave.dll, self.slave.component
        self.check(
            "fmi2SetupExperiment",
            dll.fmi2SetupExperiment(component, 0, 0.0, start_time_s, 0, 0.0),
        )
        self.check("fmi2EnterInitializationMode", dll.fmi2EnterInitializationMode(component))
        self.check("fmi2ExitInitializationMode", dll.fmi2ExitInitializationMode(component))

    def set_float64(self, refs: ctypes.Array[Any], values: ctypes.Array[Any]) -> None:
        status = self.slave.dll.fmi2SetReal(self.slave.component, refs, len(refs), values)
        self.check("fmi2SetReal", status)

    def get_float64(self, refs: ctypes.Array[Any], values: ctypes.Array[Any]) -> None:
        status = self.slave.dll.fmi2GetReal(self.slave.component, refs, len(refs), values)
        self.check("fmi2GetReal", status)

    def _in_fmi2_convention(
        self, set_values: StepFunction, do_step: StepFunction, get_values: StepFunction
    ) -> StepFunctions:
        return set_values, do_step, get_values


def _logging_callbacks(log: deque[str]) -> fmi2CallbackFunctions:
    """Callbacks whose logger appends to `log` (a Plant's own).

    The FMU hands the logger a finished text as the format, '%' written '%%', and no variadic
    arguments, so this ctypes logger reads it directly. fmpy's addLoggerProxy is not used: it
    keeps one logger for the whole process, which would send every Plant's messages to the Plant
    opened last.
    """

    def log_message(
        _env: object, _name: bytes, _status: int, _category: bytes, message: bytes
    ) -> None:
        log.append(message.decode("utf-8", "replace").replace("%%", "%"))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log_message)
    callbacks.allocateMemory = _fmpy_callbacks.allocateMemory
    callbacks.freeMemory = _fmpy_callbacks.freeMemory
    return callbacks
