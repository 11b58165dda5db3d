"""Small helpers of the FMU tests: run a Plant over an input sequence, build initial states, name
an FMI function in the Plant's FMI version, record a Plant's doStep sizes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadcosim.contract import VehicleState
from quadcosim.fmu.plant import Plant


@dataclass(frozen=True)
class PlantRun:
    """Outputs of a Plant at the communication points t_0..t_N, by FMU output name."""

    names: tuple[str, ...]
    values: np.ndarray
    """(N+1, n_outputs): row 0 right after reset, row k after step k."""

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[:, self.names.index(name)]

    def columns(self, *names: str) -> np.ndarray:
        """(N+1, len(names)) stacked outputs."""
        return np.stack([self[name] for name in names], axis=1)


def run_plant(
    plant: Plant, commands_n: np.ndarray, external_force_n: np.ndarray | None = None
) -> PlantRun:
    """Step an already reset plant once per row of commands_n (N, 4) [N] (and forces (N, 3) [N])."""
    rows = [plant.outputs()]
    for k, command in enumerate(np.asarray(commands_n, float)):
        force = None if external_force_n is None else external_force_n[k]
        rows.append(plant.step_outputs(command, force).copy())
    return PlantRun(plant.output_names, np.array(rows))


def state_from_vector(initial: np.ndarray) -> VehicleState:
    """VehicleState from the FMU's initial-state order x0..r0 (12,)."""
    initial = np.asarray(initial, float)
    return VehicleState(*(initial[i : i + 3].copy() for i in (0, 3, 6, 9)))


FMI3_NAMES = {
    "fmi2SetReal": "fmi3SetFloat64",
    "fmi2GetReal": "fmi3GetFloat64",
    "fmi2DoStep": "fmi3DoStep",
}
"""The FMI 3.0 function in place of each FMI 2.0 one the Plant calls per step."""


def fmi_function(plant: Plant, fmi2_name: str) -> str:
    """The name of an FMI 2.0 function the Plant calls, in the Plant's FMI version."""
    return fmi2_name if plant.fmi_version == "2.0" else FMI3_NAMES[fmi2_name]


def constant_commands(thrusts_n: np.ndarray | list[float], steps: int) -> np.ndarray:
    """The same rotor commands (4,) [N] repeated for `steps` steps: (steps, 4)."""
    return np.tile(np.asarray(thrusts_n, float), (steps, 1))


def do_step_sizes(plant: Plant) -> list[float]:
    """Record the communication step size [s] of every doStep `plant` makes from now on."""
    sizes: list[float] = []
    do_step = plant._do_step

    def recording(component: object, t: object, size: object, flag: object) -> int:
        sizes.append(size.value)
        return do_step(component, t, size, flag)

    plant._do_step = recording
    return sizes
