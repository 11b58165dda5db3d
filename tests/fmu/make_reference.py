"""The Quadrotor FMU's reference result (c/Quadrotor/Quadrotor_ref.csv): input, FMU run, generator.

The stored CSV is computed by the independent Python model of the FMU's equations
(tests/fmu/reference_model.py, scipy DOP853), not by the FMU itself, so comparing an FMU run with it
is a real check. Both see the same input: rotor commands f1..f4 [N] around hover, each with its own
frequency and phase, and a world-frame external force Fx, Fy, Fz [N], sampled at each
communication point and held over the step (fmpy applies an input table row at t_k for the step
from t_k). Default parameters, initial state at rest at the origin.

Regenerate from the source checkout: `python tests/fmu/make_reference.py` (writes the CSV into
fmu/c/Quadrotor/ of the checkout).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import reference_model
from fmpy import simulate_fmu
from fmpy.util import write_csv

from quadcosim.fmu.build import MODEL_IDENTIFIER, source_root
from quadcosim.vehicle import VehicleParams

REFERENCE_STOP_S = 2.0
REFERENCE_STEP_S = 0.01
REFERENCE_OUTPUTS = ("x", "y", "z", "phi", "theta", "psi", "U1")
INPUT_NAMES = ("f1", "f2", "f3", "f4", "Fx", "Fy", "Fz")
N_INITIAL_STATES = 12  # x0..r0
# Input signal: relative rotor-command amplitude, frequency [Hz] and phase [rad] per rotor;
# external force amplitude [N], frequency [Hz] and phase [rad] per world axis.
ROTOR_AMPLITUDE = (0.02, 0.015, 0.01, 0.018)
ROTOR_FREQUENCY_HZ = (1.0, 1.7, 0.6, 1.3)
ROTOR_PHASE_RAD = (0.0, 0.8, 2.1, 3.5)
FORCE_AMPLITUDE_N = (0.5, -0.4, 0.3)
FORCE_FREQUENCY_HZ = (0.5, 0.8, 1.2)
FORCE_PHASE_RAD = (0.4, 0.0, 1.5)
CHECKOUT_CSV = (
    Path(__file__).resolve().parents[2]
    / "fmu"
    / "c"
    / MODEL_IDENTIFIER
    / f"{MODEL_IDENTIFIER}_ref.csv"
)


def reference_csv_path() -> Path:
    """The reference CSV shipped with the installed package, next to the model's sources."""
    return source_root() / MODEL_IDENTIFIER / f"{MODEL_IDENTIFIER}_ref.csv"


def reference_input(
    params: VehicleParams | None = None,
    stop_s: float = REFERENCE_STOP_S,
    step_s: float = REFERENCE_STEP_S,
) -> np.ndarray:
    """Input table for fmpy: structured array (time [s], f1..f4 [N], Fx, Fy, Fz [N] world frame),
    one row per communication point t_k = k·step_s, k = 0..stop_s/step_s."""
    params = params or VehicleParams()
    time_s = np.arange(round(stop_s / step_s) + 1) * step_s
    t = time_s[:, None]
    hover_n = params.hover_thrust_n / 4.0
    rotors = hover_n * (
        1.0
        + np.multiply(
            ROTOR_AMPLITUDE,
            np.sin(2.0 * np.pi * np.multiply(ROTOR_FREQUENCY_HZ, t) + np.array(ROTOR_PHASE_RAD)),
        )
    )
    force = np.multiply(
        FORCE_AMPLITUDE_N,
        np.sin(2.0 * np.pi * np.multiply(FORCE_FREQUENCY_HZ, t) + np.array(FORCE_PHASE_RAD)),
    )
    table = np.zeros(len(time_s), dtype=[(name, np.float64) for name in ("time", *INPUT_NAMES)])
    table["time"] = time_s
    for i, name in enumerate(INPUT_NAMES):
        table[name] = rotors[:, i] if i < 4 else force[:, i - 4]
    return table


def simulate_reference_run(
    fmu_path: Path | str, start_values: dict[str, float] | None = None
) -> np.ndarray:
    """Run the FMU with fmpy on the reference input; structured array (time, REFERENCE_OUTPUTS)."""
    return simulate_fmu(
        str(fmu_path),
        start_time=0.0,
        stop_time=REFERENCE_STOP_S,
        output_interval=REFERENCE_STEP_S,
        input=reference_input(),
        output=list(REFERENCE_OUTPUTS),
        start_values=dict(start_values or {}),
    )


def model_reference(params: VehicleParams | None = None) -> np.ndarray:
    """The reference result from the scipy model: structured array (time, REFERENCE_OUTPUTS)."""
    params = params or VehicleParams()
    model = reference_model
    table = reference_input(params)
    inputs = np.stack([table[name] for name in INPUT_NAMES], axis=1)
    run = model.simulate(
        params,
        np.zeros(N_INITIAL_STATES),
        inputs[:-1, :4],
        inputs[:-1, 4:],
        REFERENCE_STEP_S,
        initial_commands_n=inputs[0, :4],
    )
    columns = ("time", *REFERENCE_OUTPUTS)
    result = np.zeros(len(run.time_s), dtype=[(name, np.float64) for name in columns])
    result["time"] = table["time"]
    for name in REFERENCE_OUTPUTS:
        result[name] = run.column(name)
    return result


def write_reference(path: Path | str | None = None) -> Path:
    """Compute the reference with the scipy model and write it as an fmpy/FMI cross-check CSV."""
    path = Path(path) if path is not None else CHECKOUT_CSV
    write_csv(str(path), model_reference())
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=None, help=f"CSV path (default: {CHECKOUT_CSV})"
    )
    args = parser.parse_args(argv)
    print(write_reference(args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
