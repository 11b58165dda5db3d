"""What the Plant asks of one FMI version (FmiAdapter), written once: fmi2_adapter.py and
fmi3_adapter.py are the two versions, and the Plant picks one when it opens the FMU."""

from __future__ import annotations

import ctypes
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

from quadcosim.fmu.fmu_binary import (
    library_file,
    library_member,
    load_library,
    loader_words,
    loading_library,
)
from quadcosim.fmu.plant_errors import FMI_WARNING, PlantError, PlantLoadError

Check = Callable[[str, int], None]
"""check(function, status): raises PlantError when status is a failure (the Plant's check)."""
StepFunction = Callable[..., int]
StepFunctions = tuple[StepFunction, StepFunction, StepFunction]
"""set(instance, refs, n, values), do_step(instance, t, h, no_set_state), get(instance, refs, n,
values): raw ctypes calls in FMI 2.0's convention, each returning the FMI status."""


class FmiAdapter(ABC):
    """One instance of an FMU of one FMI version, loaded by fmpy (its FMU2Slave or FMU3Slave in
    `slave`): the calls the Plant makes, in that version's functions.

    The three calls of a step come from step_functions() as raw ctypes functions in FMI 2.0's
    convention, so that the Plant's step is one code path for both versions. Every other call's
    status goes through `check`, which raises PlantError naming the version's function. The
    FMU's messages are appended to `log`.
    """

    FMI_VERSION: ClassVar[str]
    """The model description's fmiVersion the adapter drives."""
    PLATFORM_FOLDER: ClassVar[str]
    """The folder of this machine's binary under binaries/ (fmpy's name for it)."""
    RESET_FUNCTION: ClassVar[str]
    STEP_FUNCTIONS: ClassVar[tuple[str, str, str]]
    """The FMI functions of one step, in the order the Plant calls them: set, do step, get."""

    def __init__(
        self,
        fmu_path: Path,
        unzip_dir: Path,
        guid: str,
        model_identifier: str,
        instance_name: str,
        log: deque[str],
        check: Check,
    ) -> None:
        self.fmu_path = fmu_path
        """The .fmu file, which every error names."""
        self.unzip_dir = str(unzip_dir)
        self.guid = guid
        """FMI 2.0 guid or FMI 3.0 instantiationToken."""
        self.model_identifier = model_identifier
        self.instance_name = instance_name
        self.log = log
        self.check = check
        self.library_path = library_file(
            fmu_path, unzip_dir, self.PLATFORM_FOLDER, model_identifier
        )
        """The FMU's shared library for this machine, binaries/<folder>/<identifier><suffix>,
        resolved, and inside that folder (fmu_binary.library_file)."""
        self.library_member = library_member(self.PLATFORM_FOLDER, model_identifier)
        """The library's path in the FMU, for errors."""
        with loading_library(self.library_path):
            self.library = load_library(fmu_path, self.library_member, self.library_path)
        """Our handle of the library, which the per-step functions come from."""
        self.slave: Any = self._new_slave()
        """fmpy's FMU2Slave or FMU3Slave, holding the instance; None once freed."""

    @property
    def component(self) -> int:
        """The instance's address, as FMI passes it."""
        return self.slave.component

    def reset(self) -> None:
        """Reset the instance (fmi2Reset, fmi3Reset), or, for an FMU that refuses (as PythonFMU's
        FMI 2.0 FMUs may), free it and instantiate a new one in its place."""
        if getattr(self.slave.dll, self.RESET_FUNCTION)(self.slave.component) > FMI_WARNING:
            self._reinstantiate()

    def free(self) -> None:
        """Free the instance and unload fmpy's handle of the library; once."""
        slave, self.slave = self.slave, None
        if slave is not None:
            slave.freeInstance()

    def step_functions(self) -> StepFunctions:
        """The per-step functions, from our handle of the library (which they keep loaded):
        prototypes without argtypes, which the Plant calls with every argument already a ctypes
        object, so ctypes skips its per-argument conversion (~1 us of 4 per step). fmpy set
        argtypes on its own handle's functions."""
        functions = [getattr(self.library, name) for name in self.STEP_FUNCTIONS]
        for function in functions:
            function.restype = ctypes.c_int
        return self._in_fmi2_convention(*functions)

    def _new_slave(self) -> Any:
        """fmpy's slave of the library, instantiated. PlantLoadError naming the FMU and the
        library if fmpy cannot load it (a library without this version's functions) or the FMU
        refuses to instantiate; the working directory is kept either way."""
        with loading_library(self.library_path):
            try:
                slave = self._load_slave()
            except Exception as error:  # noqa: BLE001 - fmpy raises Exception, or AttributeError
                words = loader_words(error, self.library_path)  # for a function it lacks
                lacks = f"not an FMI {self.FMI_VERSION} library: "
                detail = lacks + words if isinstance(error, AttributeError) else words
                raise PlantLoadError(self.fmu_path, self.library_member, detail) from None
        try:
            self._instantiate(slave)
        except PlantError as refused:
            slave.freeLibrary()
            said = refused.messages[-1] if refused.messages else "no message logged"
            detail = f"{refused.function} refused to instantiate it: {said}"
            raise PlantLoadError(self.fmu_path, self.library_member, detail) from None
        return slave

    @abstractmethod
    def _load_slave(self) -> Any:
        """fmpy's FMU2Slave or FMU3Slave of the library (which loads its functions), not yet
        instantiated."""

    @abstractmethod
    def _instantiate(self, slave: Any) -> None:
        """Instantiate the FMU in `slave` (Co-Simulation, logging off); PlantError naming the
        function if the FMU refuses (returns NULL)."""

    @abstractmethod
    def _reinstantiate(self) -> None:
        """Free the instance and put a new one in its place, in `slave`."""

    @abstractmethod
    def initialize(self, start_time_s: float) -> None:
        """Enter and leave initialization mode with the experiment starting at start_time_s [s]
        (no tolerance, no stop time); the parameters are set before."""

    @abstractmethod
    def set_float64(self, refs: ctypes.Array[Any], values: ctypes.Array[Any]) -> None:
        """Set Float64 (FMI 2.0: Real) variables: the value references and their values."""

    @abstractmethod
    def get_float64(self, refs: ctypes.Array[Any], values: ctypes.Array[Any]) -> None:
        """Read Float64 (FMI 2.0: Real) variables into values, by value reference."""

    @abstractmethod
    def _in_fmi2_convention(
        self, set_values: StepFunction, do_step: StepFunction, get_values: StepFunction
    ) -> StepFunctions:
        """The version's three step functions, called as FMI 2.0's are."""
