"""Typed ctypes prototypes of every function the FMI 3.0 Quadrotor FMU exports, for tests that call
them with raw values (NaN, NULL pointers, calls in the wrong state) and read what the FMU logged."""

from __future__ import annotations

import ctypes
from ctypes import (
    POINTER,
    c_bool,
    c_char_p,
    c_double,
    c_int,
    c_int8,
    c_int16,
    c_int32,
    c_int64,
    c_size_t,
    c_uint,
    c_uint8,
    c_uint16,
    c_uint32,
    c_uint64,
    c_void_p,
)
from pathlib import Path

import fmpy
from fmpy.fmi3 import (
    fmi3ClockUpdateCallback,
    fmi3IntermediateUpdateCallback,
    fmi3LockPreemptionCallback,
    fmi3LogMessageCallback,
    fmi3UnlockPreemptionCallback,
)

from quadcosim.fmu.build import MODEL_IDENTIFIER

FMI3_OK, FMI3_ERROR = 0, 3
_I = c_void_p  # fmi3Instance
_VR = POINTER(c_uint)
_N = c_size_t


def _get_set(value: object) -> tuple[object, ...]:
    return (_VR, _N, POINTER(value), _N)


# name -> argument types after the instance; every one of these returns an fmi3Status (int).
STATUS_FUNCTIONS: dict[str, tuple[object, ...]] = {
    "fmi3SetDebugLogging": (c_bool, c_size_t, POINTER(c_char_p)),
    "fmi3EnterInitializationMode": (c_bool, c_double, c_double, c_bool, c_double),
    "fmi3ExitInitializationMode": (),
    "fmi3EnterEventMode": (),
    "fmi3Terminate": (),
    "fmi3Reset": (),
    **{
        f"fmi3{verb}{name}": _get_set(value)
        for verb in ("Get", "Set")
        for name, value in (
            ("Float32", ctypes.c_float),
            ("Float64", c_double),
            ("Int8", c_int8),
            ("UInt8", c_uint8),
            ("Int16", c_int16),
            ("UInt16", c_uint16),
            ("Int32", c_int32),
            ("UInt32", c_uint32),
            ("Int64", c_int64),
            ("UInt64", c_uint64),
            ("Boolean", c_bool),
            ("String", c_char_p),
        )
    },
    "fmi3GetBinary": (_VR, _N, POINTER(c_size_t), POINTER(c_void_p), _N),
    "fmi3SetBinary": (_VR, _N, POINTER(c_size_t), POINTER(c_void_p), _N),
    "fmi3GetClock": (_VR, _N, POINTER(c_bool)),
    "fmi3SetClock": (_VR, _N, POINTER(c_bool)),
    "fmi3GetNumberOfVariableDependencies": (c_uint, POINTER(c_size_t)),
    "fmi3GetVariableDependencies": (
        c_uint,
        POINTER(c_size_t),
        _VR,
        POINTER(c_size_t),
        POINTER(c_int),
        _N,
    ),
    "fmi3GetFMUState": (POINTER(c_void_p),),
    "fmi3SetFMUState": (c_void_p,),
    "fmi3FreeFMUState": (POINTER(c_void_p),),
    "fmi3SerializedFMUStateSize": (c_void_p, POINTER(c_size_t)),
    "fmi3SerializeFMUState": (c_void_p, POINTER(c_uint8), _N),
    "fmi3DeserializeFMUState": (POINTER(c_uint8), _N, POINTER(c_void_p)),
    "fmi3GetDirectionalDerivative": (
        _VR,
        _N,
        _VR,
        _N,
        POINTER(c_double),
        _N,
        POINTER(c_double),
        _N,
    ),
    "fmi3GetAdjointDerivative": (_VR, _N, _VR, _N, POINTER(c_double), _N, POINTER(c_double), _N),
    "fmi3EnterConfigurationMode": (),
    "fmi3ExitConfigurationMode": (),
    "fmi3GetIntervalDecimal": (_VR, _N, POINTER(c_double), POINTER(c_int)),
    "fmi3GetIntervalFraction": (_VR, _N, POINTER(c_uint64), POINTER(c_uint64), POINTER(c_int)),
    "fmi3GetShiftDecimal": (_VR, _N, POINTER(c_double)),
    "fmi3GetShiftFraction": (_VR, _N, POINTER(c_uint64), POINTER(c_uint64)),
    "fmi3SetIntervalDecimal": (_VR, _N, POINTER(c_double)),
    "fmi3SetIntervalFraction": (_VR, _N, POINTER(c_uint64), POINTER(c_uint64)),
    "fmi3SetShiftDecimal": (_VR, _N, POINTER(c_double)),
    "fmi3SetShiftFraction": (_VR, _N, POINTER(c_uint64), POINTER(c_uint64)),
    "fmi3EvaluateDiscreteStates": (),
    "fmi3UpdateDiscreteStates": (
        POINTER(c_bool),
        POINTER(c_bool),
        POINTER(c_bool),
        POINTER(c_bool),
        POINTER(c_bool),
        POINTER(c_double),
    ),
    "fmi3EnterContinuousTimeMode": (),
    "fmi3CompletedIntegratorStep": (c_bool, POINTER(c_bool), POINTER(c_bool)),
    "fmi3SetTime": (c_double,),
    "fmi3SetContinuousStates": (POINTER(c_double), _N),
    "fmi3GetContinuousStateDerivatives": (POINTER(c_double), _N),
    "fmi3GetEventIndicators": (POINTER(c_double), _N),
    "fmi3GetContinuousStates": (POINTER(c_double), _N),
    "fmi3GetNominalsOfContinuousStates": (POINTER(c_double), _N),
    "fmi3GetNumberOfEventIndicators": (POINTER(c_size_t),),
    "fmi3GetNumberOfContinuousStates": (POINTER(c_size_t),),
    "fmi3EnterStepMode": (),
    "fmi3GetOutputDerivatives": (_VR, _N, POINTER(c_int32), POINTER(c_double), _N),
    "fmi3DoStep": (
        c_double,
        c_double,
        c_bool,
        POINTER(c_bool),
        POINTER(c_bool),
        POINTER(c_bool),
        POINTER(c_double),
    ),
    "fmi3ActivateModelPartition": (c_uint, c_double),
}
SUPPORTED_FUNCTIONS = {
    "fmi3SetDebugLogging",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
    "fmi3Terminate",
    "fmi3Reset",
    "fmi3GetFloat64",
    "fmi3SetFloat64",
    "fmi3DoStep",
}
TYPES_WITHOUT_VARIABLES = tuple(
    name
    for name in STATUS_FUNCTIONS
    if name[4:7] in ("Get", "Set")
    and name.removeprefix("fmi3Get").removeprefix("fmi3Set")
    in (
        "Float32",
        "Int8",
        "UInt8",
        "Int16",
        "UInt16",
        "Int32",
        "UInt32",
        "Int64",
        "UInt64",
        "Boolean",
        "String",
        "Binary",
        "Clock",
    )
)
"""Get and Set of the types the model has no variable of: zero value references are fine."""
UNSUPPORTED_FUNCTIONS = tuple(
    name
    for name in STATUS_FUNCTIONS
    if name not in SUPPORTED_FUNCTIONS and name not in TYPES_WITHOUT_VARIABLES
)
"""The functions this Co-Simulation FMU refuses on any instance."""


def null_arguments(name: str) -> list[object]:
    """Zero, false or NULL for every argument after the instance."""
    return [
        0 if t in (c_int, c_uint, c_size_t, c_double, c_bool) else None
        for t in STATUS_FUNCTIONS[name]
    ]


class Fmi3Library:
    """The FMI 3.0 FMU's shared library with a prototype for each exported function."""

    def __init__(self, unzipped: Path) -> None:
        binary = f"{MODEL_IDENTIFIER}{fmpy.sharedLibraryExtension}"
        self.dll = ctypes.CDLL(str(Path(unzipped) / "binaries" / fmpy.platform_tuple / binary))
        self.dll.fmi3InstantiateCoSimulation.argtypes = [
            c_char_p,
            c_char_p,
            c_char_p,
            c_bool,
            c_bool,
            c_bool,
            c_bool,
            _VR,
            c_size_t,
            c_void_p,
            fmi3LogMessageCallback,
            fmi3IntermediateUpdateCallback,
        ]
        self.dll.fmi3InstantiateModelExchange.argtypes = [
            c_char_p,
            c_char_p,
            c_char_p,
            c_bool,
            c_bool,
            c_void_p,
            fmi3LogMessageCallback,
        ]
        self.dll.fmi3InstantiateScheduledExecution.argtypes = [
            c_char_p,
            c_char_p,
            c_char_p,
            c_bool,
            c_bool,
            c_void_p,
            fmi3LogMessageCallback,
            fmi3ClockUpdateCallback,
            fmi3LockPreemptionCallback,
            fmi3UnlockPreemptionCallback,
        ]
        for name in (
            "fmi3InstantiateCoSimulation",
            "fmi3InstantiateModelExchange",
            "fmi3InstantiateScheduledExecution",
        ):
            getattr(self.dll, name).restype = c_void_p
        self.dll.fmi3FreeInstance.argtypes = [c_void_p]
        self.dll.fmi3FreeInstance.restype = None
        self.dll.fmi3GetVersion.restype = c_char_p
        for name, argtypes in STATUS_FUNCTIONS.items():
            function = getattr(self.dll, name)
            function.argtypes = [_I, *argtypes]
            function.restype = c_int

    def call(self, name: str, instance: int | None, *args: object) -> int:
        return getattr(self.dll, name)(instance, *args)


class Messages:
    """A logger callback and the (status, text) pairs it received."""

    def __init__(self) -> None:
        self.messages: list[tuple[int, str]] = []

        def log(_env: object, status: int, _category: bytes, text: bytes) -> None:
            self.messages.append((status, text.decode("utf-8", "replace")))

        self.callback = fmi3LogMessageCallback(log)


class LiveInstance:
    """One Co-Simulation instance of the FMU and the messages it logged, as (status, text).

    The logger is this instance's own, so two instances never read each other's messages."""

    def __init__(self, library: Fmi3Library, token: str, name: str = "raw") -> None:
        self.library = library
        self._log = Messages()
        self.messages = self._log.messages
        self.component = library.dll.fmi3InstantiateCoSimulation(
            name.encode(),
            token.encode(),
            None,
            False,
            False,
            False,
            False,
            None,
            0,
            None,
            self._log.callback,
            fmi3IntermediateUpdateCallback(),
        )
        if not self.component:
            raise RuntimeError(f"fmi3InstantiateCoSimulation returned NULL: {self.messages}")
        self.event, self.terminate, self.early = c_bool(True), c_bool(True), c_bool(True)
        self.last_time = c_double(-1.0)

    def __call__(self, name: str, *args: object) -> int:
        return self.library.call(name, self.component, *args)

    def set_float64(self, refs: list[int], values: list[float], n_values: int | None = None) -> int:
        return self(
            "fmi3SetFloat64",
            (c_uint * len(refs))(*refs),
            len(refs),
            (c_double * len(values))(*values),
            len(values) if n_values is None else n_values,
        )

    def get_float64(self, refs: list[int], n_values: int | None = None) -> tuple[int, list[float]]:
        values = (c_double * len(refs))()
        count = len(refs) if n_values is None else n_values
        status = self("fmi3GetFloat64", (c_uint * len(refs))(*refs), len(refs), values, count)
        return status, list(values)

    def do_step(self, t_s: float, step_s: float) -> int:
        """fmi3DoStep; its reports land in .event, .terminate, .early and .last_time."""
        return self(
            "fmi3DoStep",
            t_s,
            step_s,
            True,
            ctypes.byref(self.event),
            ctypes.byref(self.terminate),
            ctypes.byref(self.early),
            ctypes.byref(self.last_time),
        )

    def initialise(self, values: dict[int, float] | None = None, start_s: float = 0.0) -> None:
        """Enter initialisation at start_s, set the values by value reference, exit; all OK."""
        assert self("fmi3EnterInitializationMode", False, 0.0, start_s, False, 0.0) == FMI3_OK
        if values:
            assert self.set_float64(list(values), list(values.values())) == FMI3_OK
        assert self("fmi3ExitInitializationMode") == FMI3_OK, self.messages

    def last_message(self) -> str:
        return self.messages[-1][1] if self.messages else ""

    def free(self) -> None:
        if self.component:
            self.library.dll.fmi3FreeInstance(self.component)
            self.component = None
