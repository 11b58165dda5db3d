"""Plant.step_outputs(..., steps=n): n communication steps with the inputs held, in one call. On
our FMU it is one doStep of n steps, bit for bit n doSteps of one (its RK4 steps of h_internal
read no time); the flight-computer loop steps the 1 ms grid so."""

from __future__ import annotations

import numpy as np
import pytest
from fmu_helpers import do_step_sizes

from quadcosim.contract import VehicleState
from quadcosim.fmu.plant import PlantDiverged
from quadcosim.vehicle import VehicleParams

GRID_S = 0.001
LAGGED = VehicleParams(motor_time_constant_s=0.02)
"""With the motor lag: the rotor states are integrated too."""
START = VehicleState(
    np.array([0.1, -0.2, 1.0]),
    np.array([0.3, 0.1, -0.2]),
    np.array([0.05, -0.04, 0.3]),
    np.array([0.2, -0.1, 0.05]),
)
RUNS = ((np.array([3.1, 3.6, 3.3, 3.8]), 1), (np.array([4.0, 2.9, 3.5, 3.2]), 9))
"""(rotor thrusts [N], grid steps held): a control period as the loop steps it, a command
taking effect 1 ms in; then more periods of other lengths."""
FORCE_N = np.array([0.4, -0.3, 0.1])


def _flown(plant, held: bool, runs=RUNS, force=FORCE_N) -> np.ndarray:
    """The outputs after each run, stepping each run in one call (held) or step by step."""
    plant.reset(START)
    rows = []
    for thrusts, steps in (*runs, *((t * 0.97, n + 2) for t, n in runs)):
        if held:
            rows.append(plant.step_outputs(thrusts, force, steps).copy())
        else:
            for _ in range(steps):
                out = plant.step_outputs(thrusts, force)
            rows.append(out.copy())
    return np.array(rows)


@pytest.mark.parametrize("step_s", [GRID_S, 2 * GRID_S])
def test_held_steps_are_the_single_steps_bit_for_bit(make_plant, step_s) -> None:
    plant = make_plant(LAGGED, step_s=step_s, integration_step_s=GRID_S)
    single = _flown(plant, held=False)
    sizes = do_step_sizes(plant)
    held = _flown(plant, held=True)
    assert np.array_equal(held, single)
    assert plant.time_s == pytest.approx(sum(2 * n + 2 for _, n in RUNS) * step_s)
    assert sizes == [n * step_s for _, n in RUNS] + [(n + 2) * step_s for _, n in RUNS]
    # negative controls: the comparison sees one ulp of force, and the same span taken as
    # one RK4 step of 10 ms
    nudged = _flown(plant, held=True, force=np.nextafter(FORCE_N, 1.0))
    assert not np.array_equal(nudged, single)
    coarse = make_plant(LAGGED, step_s=10 * step_s, integration_step_s=10 * GRID_S)
    coarse.reset(START)
    plant.reset(START)
    thrusts = RUNS[0][0]
    assert not np.array_equal(
        coarse.step_outputs(thrusts, FORCE_N), plant.step_outputs(thrusts, FORCE_N, 10)
    )


def test_a_diverged_held_step_undoes_the_whole_call(make_plant) -> None:
    """Our FMU undoes a step that makes its state non-finite: here the whole call's five steps,
    whose span the error names (stepped one by one, the first step's span)."""
    plant = make_plant(step_s=GRID_S, integration_step_s=GRID_S)
    plant.reset(START)
    before = plant.step_outputs(RUNS[0][0], FORCE_N, 3).copy()
    with pytest.raises(PlantDiverged, match=r"from t = 0\.003\d* to 0\.008"):
        plant.step_outputs(RUNS[0][0], np.array([1e308, 0.0, 0.0]), 5)
    assert plant.time_s == pytest.approx(3 * GRID_S)
    np.testing.assert_array_equal(plant.outputs(), before)
