"""The FMU run by fmpy matches the stored reference CSV (made by the independent scipy model)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from fmpy.util import read_csv, validate_result
from make_reference import (
    REFERENCE_OUTPUTS,
    REFERENCE_STEP_S,
    REFERENCE_STOP_S,
    model_reference,
    reference_csv_path,
    simulate_reference_run,
    write_reference,
)

from quadcosim.vehicle import VehicleParams

STRICT_ATOL = 1e-6  # [m], [rad], [N]
PERTURBED_MASS_KG = VehicleParams().mass_kg * 1.01


def test_stored_csv_is_the_current_scipy_model_result(tmp_path: Path) -> None:
    stored = read_csv(reference_csv_path())
    assert stored.dtype.names == ("time", *REFERENCE_OUTPUTS)
    assert stored["time"][-1] == REFERENCE_STOP_S
    np.testing.assert_allclose(np.diff(stored["time"]), REFERENCE_STEP_S, rtol=1e-9)
    regenerated = read_csv(write_reference(tmp_path / "ref.csv"))
    direct = model_reference()
    for name in stored.dtype.names:
        np.testing.assert_array_equal(regenerated[name], direct[name], err_msg=name)  # round trip
        np.testing.assert_allclose(stored[name], direct[name], rtol=0, atol=1e-9, err_msg=name)


def test_fmu_result_validates_against_the_reference(versioned_fmu_path: Path) -> None:
    reference = read_csv(reference_csv_path())
    result = simulate_reference_run(versioned_fmu_path)
    assert validate_result(result, reference, stop_time=REFERENCE_STOP_S) == 0
    np.testing.assert_array_equal(result["time"], reference["time"])
    for name in REFERENCE_OUTPUTS:
        np.testing.assert_allclose(
            result[name], reference[name], rtol=0, atol=STRICT_ATOL, err_msg=name
        )


def test_a_one_percent_heavier_vehicle_fails_the_validation(versioned_fmu_path: Path) -> None:
    reference = read_csv(reference_csv_path())
    result = simulate_reference_run(versioned_fmu_path, start_values={"m": PERTURBED_MASS_KG})
    assert validate_result(result, reference, stop_time=REFERENCE_STOP_S) > 0.1
