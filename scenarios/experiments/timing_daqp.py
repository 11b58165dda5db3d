"""DAQP on the emulated cores: its figures fitted as OSQP's are (docs/timing.md, "DAQP").

DAQP's C sources are not in its wheel: they come from its sdist (`pip download daqp
--no-binary :all: --no-deps`, unpacked; the folder holding `csrc/`). Each QP point is flown on
DAQP (the desktop's solves and their active-set changes), its QP set up by DAQP on the board
(not counted) and each recorded step's update and solve counted (timing/calibration/c/
daqp_harness.c, single precision). The records are priced by the cycle table and DAQP's terms
(cost_model.DAQP_TERMS) fitted on the points not held out, as `quadcosim timing calibrate`
fits OSQP's.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from quadcosim.controller.mpc_export import gradient_map
from quadcosim.errors import SetupError
from quadcosim.scenarios.experiments.timing_calibration import (
    RESULTS_FILE,
    TARGETS_FOLDER,
    CalibrationPlan,
    fit_section,
    refuse_double_precision,
)
from quadcosim.scenarios.experiments.timing_emulation import Emulator, record_of_region
from quadcosim.scenarios.experiments.timing_points import QpRecording, record_qp
from quadcosim.timing.calibration.harness_data import daqp_points_header
from quadcosim.timing.calibration.toolchain import (
    C_SOURCES,
    Core,
    build_firmware,
    build_plugin,
    find_toolchain,
)
from quadcosim.timing.cost_model import qp_counts, solver_keys
from quadcosim.timing.targets import flight_computer_toml, load_flight_computer
from quadcosim.timing.work import DAQP

DAQP_DEFINES = ("-DDAQP_SINGLE_PRECISION",)
DAQP_RESULTS_FILE = RESULTS_FILE.replace(".json", "_daqp.json")


def daqp_source_folder(sdist: Path) -> Path:
    """The `csrc` folder of an unpacked DAQP sdist (or the folder itself); SetupError if it
    holds no DAQP sources."""
    for folder in (sdist / "csrc", sdist):
        if (folder / "src" / "daqp.c").is_file() and (folder / "include" / "api.h").is_file():
            return folder
    raise SetupError(
        f"{sdist}: no DAQP C sources (csrc/src/daqp.c); unpack the sdist of `pip download "
        "daqp --no-binary :all: --no-deps` and give its folder"
    )


def emulate_daqp(
    emulator: Emulator, core: Core, recording: QpRecording, csrc: Path
) -> list[dict[str, Any]]:
    """The solve records of a QP point flown on DAQP, on `core`."""
    point, mpc = recording.point, recording.mpc
    folder = emulator.folder / "daqp" / point.name
    folder.mkdir(parents=True, exist_ok=True)
    g, c = gradient_map(mpc)
    parameters = np.array([solve.parameters for solve in recording.solves])
    qp = {"hessian": mpc.hessian, "constraint": mpc.constraint}
    qp |= {"lower": mpc.lower, "upper": mpc.upper}
    (folder / "daqp_points.h").write_text(daqp_points_header(qp, g, c, parameters))
    sources = [*sorted((csrc / "src").glob("*.c")), C_SOURCES / "daqp_harness.c"]
    elf = build_firmware(
        emulator.tools,
        core,
        sources,
        [folder, csrc / "include"],
        folder / f"daqp-{core.name}.elf",
        DAQP_DEFINES,
    )
    regions, lines, pricer = emulator.run(core, elf)
    records = []
    for counts, line in zip(regions, lines, strict=True):
        fields = line.split()
        step, iterations, flag = (int(f) for f in fields[1:4])
        desktop = recording.solves[step].work  # its working sets: the flown solve's
        work = dataclasses.replace(desktop, iterations=iterations)
        records.append(
            record_of_region(
                "solve",
                pricer,
                counts,
                step=step,
                point=point.name,
                held_out=point.held_out,
                counts=list(qp_counts(work)),
                iterations=iterations,
                status=flag,
                desktop_iterations=desktop.iterations,
                active=[desktop.active_start, desktop.active_end],
            )
        )
    return records


def calibrate_daqp(
    sdist: Path, folder: Path, plan: CalibrationPlan, say: Callable[[str], None] = print
) -> dict[str, Any]:
    """DAQP's records and fitted figures on every core of the plan (work files in
    `folder`): the results document (docs/timing.md renders its table). A point whose
    emulated solves do double precision work (single-precision DAQP falling back to its
    proximal iterations, which call newlib's double sqrt) or an instruction the cycle table
    does not price is excluded, and the reason kept (`excluded`)."""
    csrc = daqp_source_folder(sdist)
    tools = find_toolchain()
    folder.mkdir(parents=True, exist_ok=True)
    emulator = Emulator(tools, build_plugin(tools, folder), folder)
    say(f"flying {len(plan.points)} QP points on DAQP")
    recordings = [record_qp(point, plan.solves_per_point, DAQP) for point in plan.points]
    cores = {}
    for core in plan.cores:
        say(f"emulating DAQP on {core.name} (QEMU {core.board})")
        records, excluded = [], {}
        for recording in recordings:
            try:
                point_records = emulate_daqp(emulator, core, recording, csrc)
                refuse_double_precision(core, point_records)
            except (SetupError, ValueError) as error:
                excluded[recording.point.name] = str(error).splitlines()[0]
                say(f"  {recording.point.name}: excluded ({excluded[recording.point.name]})")
                continue
            records += point_records
        cores[core.name] = {
            "target": core.target,
            "board": core.board,
            "daqp": fit_section(solver_keys(DAQP), records),
            "excluded": excluded,
        }
    info = (csrc.parent / "PKG-INFO").read_text().splitlines()
    version = next(
        (line.split(":", 1)[1].strip() for line in info if line.startswith("Version:")), "?"
    )
    return {
        "solver": f"DAQP {version} C (its sdist's csrc/), DAQP_SINGLE_PRECISION",
        "plan": {
            "points": [dataclasses.asdict(p) | {"name": p.name} for p in plan.points],
            "solves_per_point": plan.solves_per_point,
        },
        "cores": cores,
    }


def run_daqp_calibration(
    sdist: Path, out: Path, work: Path, plan: CalibrationPlan | None = None
) -> list[Path]:
    """Calibrate DAQP, write OUT/DAQP_RESULTS_FILE, and give each calibrated target file in
    OUT/flight_computers (or, where OUT has none, the shipped one, written to OUT) its
    [daqp] table: the paths written."""
    results = calibrate_daqp(sdist, work, plan or CalibrationPlan())
    (out / TARGETS_FOLDER).mkdir(parents=True, exist_ok=True)
    written = [out / DAQP_RESULTS_FILE]
    written[0].write_text(json.dumps(results, separators=(",", ":")) + "\n")
    for core in results["cores"].values():
        path = out / TARGETS_FOLDER / f"{core['target']}.toml"
        target = load_flight_computer(path if path.is_file() else core["target"])
        figures = tuple(core["daqp"]["figures"][key] for key in solver_keys(DAQP))
        target = dataclasses.replace(target, qp_cycles={**target.qp_cycles, DAQP: figures})
        header = f"Flight computer {target.name}: docs/timing.md"
        path.write_text(flight_computer_toml(target, header))
        written.append(path)
    return written
