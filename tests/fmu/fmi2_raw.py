"""Typed ctypes prototypes of every function the Quadrotor FMU exports, for tests that call them
with raw values (NaN, NULL pointers, calls in the wrong state) and read what the FMU logged."""

from __future__ import annotations

import ctypes
from ctypes import POINTER, c_char, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

import fmpy
from fmpy.fmi2 import defaultCallbacks as fmpy_callbacks
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from quadcosim.fmu.build import MODEL_IDENTIFIER

FMI2_OK, FMI2_ERROR = 0, 3
FMI2_COSIMULATION = 1
FMI2_LAST_SUCCESSFUL_TIME = 2  # fmi2StatusKind fmi2LastSuccessfulTime
_C = c_void_p  # fmi2Component
_VR = POINTER(c_uint)
# name -> argument types after the component; every one of these returns an fmi2Status (int).
STATUS_FUNCTIONS: dict[str, tuple[object, ...]] = {
    "fmi2SetDebugLogging": (c_int, c_size_t, POINTER(c_char_p)),
    "fmi2SetupExperiment": (c_int, c_double, c_double, c_int, c_double),
    "fmi2EnterInitializationMode": (),
    "fmi2ExitInitializationMode": (),
    "fmi2Terminate": (),
    "fmi2Reset": (),
    "fmi2GetReal": (_VR, c_size_t, POINTER(c_double)),
    "fmi2GetInteger": (_VR, c_size_t, POINTER(c_int)),
    "fmi2GetBoolean": (_VR, c_size_t, POINTER(c_int)),
    "fmi2GetString": (_VR, c_size_t, POINTER(c_char_p)),
    "fmi2SetReal": (_VR, c_size_t, POINTER(c_double)),
    "fmi2SetInteger": (_VR, c_size_t, POINTER(c_int)),
    "fmi2SetBoolean": (_VR, c_size_t, POINTER(c_int)),
    "fmi2SetString": (_VR, c_size_t, POINTER(c_char_p)),
    "fmi2GetFMUstate": (POINTER(c_void_p),),
    "fmi2SetFMUstate": (c_void_p,),
    "fmi2FreeFMUstate": (POINTER(c_void_p),),
    "fmi2SerializedFMUstateSize": (c_void_p, POINTER(c_size_t)),
    "fmi2SerializeFMUstate": (c_void_p, POINTER(c_char), c_size_t),
    "fmi2DeSerializeFMUstate": (POINTER(c_char), c_size_t, POINTER(c_void_p)),
    "fmi2GetDirectionalDerivative": (
        _VR,
        c_size_t,
        _VR,
        c_size_t,
        POINTER(c_double),
        POINTER(c_double),
    ),
    "fmi2SetRealInputDerivatives": (_VR, c_size_t, POINTER(c_int), POINTER(c_double)),
    "fmi2GetRealOutputDerivatives": (_VR, c_size_t, POINTER(c_int), POINTER(c_double)),
    "fmi2DoStep": (c_double, c_double, c_int),
    "fmi2CancelStep": (),
    "fmi2GetStatus": (c_int, POINTER(c_int)),
    "fmi2GetRealStatus": (c_int, POINTER(c_double)),
    "fmi2GetIntegerStatus": (c_int, POINTER(c_int)),
    "fmi2GetBooleanStatus": (c_int, POINTER(c_int)),
    "fmi2GetStringStatus": (c_int, POINTER(c_char_p)),
    "fmi2EnterEventMode": (),
    "fmi2NewDiscreteStates": (c_void_p,),
    "fmi2EnterContinuousTimeMode": (),
    "fmi2CompletedIntegratorStep": (c_int, POINTER(c_int), POINTER(c_int)),
    "fmi2SetTime": (c_double,),
    "fmi2SetContinuousStates": (POINTER(c_double), c_size_t),
    "fmi2GetDerivatives": (POINTER(c_double), c_size_t),
    "fmi2GetEventIndicators": (POINTER(c_double), c_size_t),
    "fmi2GetContinuousStates": (POINTER(c_double), c_size_t),
    "fmi2GetNominalsOfContinuousStates": (POINTER(c_double), c_size_t),
}
UNSUPPORTED_FUNCTIONS = (
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
)
"""The functions this Co-Simulation FMU refuses on any instance (fmi2GetRealStatus answers
fmi2LastSuccessfulTime, so it is not among them)."""


def null_arguments(name: str) -> list[object]:
    """Zero or NULL for every argument after the component."""
    return [0 if t in (c_int, c_size_t, c_double) else None for t in STATUS_FUNCTIONS[name]]


class Fmi2Library:
    """The FMU's shared library with a prototype for each exported function."""

    def __init__(self, unzipped: Path) -> None:
        binary = f"{MODEL_IDENTIFIER}{fmpy.sharedLibraryExtension}"
        self.dll = ctypes.CDLL(str(Path(unzipped) / "binaries" / fmpy.platform / binary))
        self.dll.fmi2Instantiate.argtypes = [
            c_char_p,
            c_int,
            c_char_p,
            c_char_p,
            POINTER(fmi2CallbackFunctions),
            c_int,
            c_int,
        ]
        self.dll.fmi2Instantiate.restype = c_void_p
        self.dll.fmi2FreeInstance.argtypes = [c_void_p]
        self.dll.fmi2FreeInstance.restype = None
        for name, argtypes in STATUS_FUNCTIONS.items():
            function = getattr(self.dll, name)
            function.argtypes = [_C, *argtypes]
            function.restype = c_int

    def call(self, name: str, component: int | None, *args: object) -> int:
        return getattr(self.dll, name)(component, *args)


class LiveInstance:
    """One instance of the FMU and the messages it logged, as (status, text).

    The logger is this instance's own (the FMU passes finished texts, see fmi2_cosim.c), not
    fmpy's process-wide proxy, so two instances never read each other's messages."""

    def __init__(self, library: Fmi2Library, guid: str, name: str = "raw") -> None:
        self.library = library
        self.messages: list[tuple[int, str]] = []

        def log(_env: object, _name: bytes, status: int, _category: bytes, text: bytes) -> None:
            self.messages.append((status, text.decode("utf-8", "replace").replace("%%", "%")))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(log)
        self.callbacks.allocateMemory = fmpy_callbacks.allocateMemory
        self.callbacks.freeMemory = fmpy_callbacks.freeMemory
        self.component = library.dll.fmi2Instantiate(
            name.encode(), FMI2_COSIMULATION, guid.encode(), b"", self.callbacks, 0, 0
        )
        if not self.component:
            raise RuntimeError(f"fmi2Instantiate returned NULL: {self.messages}")

    def __call__(self, name: str, *args: object) -> int:
        return self.library.call(name, self.component, *args)

    def set_real(self, refs: list[int], values: list[float]) -> int:
        return self(
            "fmi2SetReal",
            (c_uint * len(refs))(*refs),
            len(refs),
            (c_double * len(values))(*values),
        )

    def get_real(self, refs: list[int]) -> tuple[int, list[float]]:
        values = (c_double * len(refs))()
        status = self("fmi2GetReal", (c_uint * len(refs))(*refs), len(refs), values)
        return status, list(values)

    def last_successful_time(self) -> float:
        value = c_double()
        status = self("fmi2GetRealStatus", FMI2_LAST_SUCCESSFUL_TIME, ctypes.byref(value))
        assert status == FMI2_OK
        return value.value

    def initialise(self, values: dict[int, float] | None = None, start_s: float = 0.0) -> None:
        """Setup, set the values by value reference, enter and exit initialisation; all OK."""
        assert self("fmi2SetupExperiment", 0, 0.0, start_s, 0, 0.0) == FMI2_OK
        assert self("fmi2EnterInitializationMode") == FMI2_OK
        if values:
            assert self.set_real(list(values), list(values.values())) == FMI2_OK
        assert self("fmi2ExitInitializationMode") == FMI2_OK, self.messages

    def last_message(self) -> str:
        return self.messages[-1][1] if self.messages else ""

    def free(self) -> None:
        if self.component:
            self.library.dll.fmi2FreeInstance(self.component)
            self.component = None
