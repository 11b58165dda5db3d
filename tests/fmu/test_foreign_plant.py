"""A plant FMU we did not build: the Python plant of tests/fmu/foreign/, exported by PythonFMU (FMI
2.0) and PythonFMU3 (FMI 3.0) in this session, mapped through [plant.variables], flies the figure-8
as our C FMU does; wrong FMUs are refused before anything flies, in one line.

Longer than 400 lines because every test here flies or edits the FMUs one session fixture
exports (PythonFMU builds take seconds each): split over two files, pytest-xdist's loadfile
would build them on both workers."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmu_helpers import do_step_sizes

from quadcosim.errors import InputError
from quadcosim.fmu.interface import check_interface
from quadcosim.fmu.plant import Plant, PlantError
from quadcosim.registry import CONTROLLER_NAMES
from quadcosim.scenarios.experiments.run import prepare_scenario, run_flight
from quadcosim.scenarios.spec.scenario import ScenarioError, load_scenario
from quadcosim.vehicle import VehicleParams

pytest.importorskip("pythonfmu")
pytest.importorskip("pythonfmu3")

FOREIGN = Path(__file__).parent / "foreign"
FLIGHT_S = 3.0
AGREEMENT_M = 1e-4
CONTROLLERS = ("pid", "mpc", "cascade", "parallel")
WALK_THROUGH = Path(__file__).resolve().parents[2] / "docs" / "own-plant.md"
"""The doc whose commands, scenario file and Python example these tests fly as written."""


def _doc_blocks(language: str) -> list[str]:
    text = WALK_THROUGH.read_text(encoding="utf-8")
    return re.findall(rf"```{language}\n(.*?)```", text, flags=re.DOTALL)


SCENARIO_FILE = _doc_blocks("toml")[0]
MAPPING = SCENARIO_FILE[SCENARIO_FILE.index("[plant.variables]") :]
"""The mapping of docs/own-plant.md: plant-interface name = the Python plant's name."""
BUILD_COMMANDS = [
    line.split("#")[0].split()
    for line in _doc_blocks("")[0].splitlines()
    if line.startswith(("pythonfmu ", "pythonfmu3 "))
]
"""The doc's export commands: `pythonfmu build -f SCRIPT quadrotor_physics.py -d ~/plants`."""


def _mapping(text: str = MAPPING) -> dict[str, str]:
    lines = [line.split(" = ") for line in text.splitlines()[1:] if " = " in line]
    return {name: value.strip('"') for name, value in lines}


@pytest.fixture(scope="session")
def foreign_fmus(tmp_path_factory) -> dict[str, Path]:
    """{"2.0": ForeignQuad2.fmu, "3.0": ForeignQuad3.fmu}, built once per session by the export
    commands of docs/own-plant.md, on a copy of tests/fmu/foreign/, into a fresh ~/plants."""
    source, plants = tmp_path_factory.mktemp("foreign"), tmp_path_factory.mktemp("home") / "plants"
    for script in FOREIGN.glob("*.py"):
        shutil.copy(script, source / script.name)
    assert len(BUILD_COMMANDS) == 2, BUILD_COMMANDS
    for tool, *arguments in BUILD_COMMANDS:
        arguments = [str(plants) if a == "~/plants" else a for a in arguments]
        subprocess.run(
            [sys.executable, "-m", tool, *arguments],
            cwd=source,
            check=True,
            capture_output=True,
            timeout=120,
        )
    return {"2.0": plants / "ForeignQuad2.fmu", "3.0": plants / "ForeignQuad3.fmu"}


def test_the_walk_through_flies_as_written(foreign_fmus) -> None:
    """docs/own-plant.md's scenario file beside the FMUs in ~/plants, and its Python example run
    with HOME there: it flies the scenario's FMU and prints that FMU's hash."""
    plants = foreign_fmus["2.0"].parent
    (plants / "figure8-python.toml").write_text(SCENARIO_FILE, encoding="utf-8")
    (example,) = _doc_blocks("python")
    checkout = str(Path(__file__).resolve().parents[2])
    environment = {**os.environ, "HOME": str(plants.parent), "PYTHONPATH": checkout}
    done = subprocess.run(
        [sys.executable, "-c", example],
        cwd=plants,
        env=environment,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    rmse_m, sha256 = done.stdout.split()
    assert sha256 == hashlib.sha256(foreign_fmus["2.0"].read_bytes()).hexdigest()
    assert 0.0 < float(rmse_m) < 1.0


def _scenario_file(folder: Path, fmu: Path, plant: str = "", mapping: str = MAPPING) -> Path:
    """A short figure-8 on `fmu`, named relative to the scenario file."""
    (folder / fmu.name).write_bytes(fmu.read_bytes())
    path = folder / f"figure8-on-{fmu.stem}.toml"
    text = load_scenario("figure8").source
    base = Path(text).read_text().split("[plant]")[0]
    path.write_text(f'{base}\n[plant]\nfmu = "{fmu.name}"\n{plant}\n{mapping}')
    return path


@pytest.fixture(scope="module")
def reference_flights() -> dict[str, np.ndarray]:
    """Each controller's figure-8 positions on our C FMU."""
    scenario = prepare_scenario("figure8", duration_s=FLIGHT_S)
    return {c: run_flight(scenario, c).record.position_m for c in CONTROLLERS}


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_every_controller_flies_the_figure8_on_the_foreign_plant_as_on_ours(
    foreign_fmus, reference_flights, tmp_path, version
) -> None:
    path = _scenario_file(tmp_path, foreign_fmus[version])
    scenario = prepare_scenario(path, duration_s=FLIGHT_S)
    assert scenario.plant_fmu == tmp_path / foreign_fmus[version].name
    for controller in CONTROLLERS:
        result = run_flight(scenario, controller)
        assert result.status == "completed", (controller, result.message)
        assert (result.plant["fmu"], result.plant["ours"]) == (
            str(scenario.plant_fmu.resolve()),
            False,
        )
        difference = result.record.position_m - reference_flights[controller]
        rmse = float(np.sqrt(np.mean(np.sum(difference**2, axis=1))))
        assert rmse < AGREEMENT_M, (version, controller, rmse)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_the_foreign_plant_flies_in_lockstep(foreign_fmus, tmp_path, version) -> None:
    """Lockstep over UDP, every controller, a 1 s figure-8: the same flight as in-process (the
    controller process sees the same states)."""
    path = _scenario_file(tmp_path, foreign_fmus[version])
    scenario = prepare_scenario(path, duration_s=1.0)
    for controller in CONTROLLER_NAMES:
        lockstep = run_flight(scenario, controller, transport="lockstep")
        inproc = run_flight(scenario, controller)
        assert lockstep.status == "completed", lockstep.message
        difference = lockstep.record.position_m - inproc.record.position_m
        assert float(np.max(np.abs(difference))) < AGREEMENT_M


def test_the_cli_flies_a_foreign_fmu_given_by_flag(foreign_fmus, tmp_path, quadcosim_here) -> None:
    """quadcosim run --plant-fmu: the FMU of the flag, the mapping of the scenario. The command
    line in this process: the flag is parsed and flown the same (tests/scenarios/experiments
    starts the real executable)."""
    path = tmp_path / "mapped.toml"
    base = Path(load_scenario("figure8").source).read_text().split("[plant]")[0]
    path.write_text(f"{base}\n{MAPPING}")
    out = tmp_path / "run"
    done = quadcosim_here(
        "run",
        "--scenario",
        path,
        "--controller",
        "parallel",
        "--plant-fmu",
        foreign_fmus["3.0"],
        "--duration",
        "1",
        "--no-plots",
        "--out",
        out,
    )
    assert done.returncode == 0, done.stderr
    plant = json.loads((out / "result.json").read_text(encoding="utf-8"))["plant"]
    sha256 = hashlib.sha256(foreign_fmus["3.0"].read_bytes()).hexdigest()
    assert plant == {"fmu": str(foreign_fmus["3.0"].resolve()), "sha256": sha256, "ours": False}


def test_the_nominal_model_comes_from_the_fmu_start_values(foreign_fmus, tmp_path) -> None:
    path = _scenario_file(tmp_path, foreign_fmus["2.0"], plant="mass_kg = 1.5")
    scenario = load_scenario(path)
    assert scenario.nominal_params() == VehicleParams()  # the Python plant's start values
    assert scenario.plant_params().mass_kg == 1.5
    interface = check_interface(foreign_fmus["2.0"], _mapping())
    assert interface.starts["m"] == 1.4 and interface.names["x"] == "body.r[1]"


def test_an_override_the_fmu_has_no_parameter_for_is_an_error(foreign_fmus, tmp_path) -> None:
    mapping = MAPPING.replace('Ixx = "J[1]"\n', "")
    path = _scenario_file(tmp_path, foreign_fmus["2.0"], plant="ixx_kg_m2 = 0.03", mapping=mapping)
    with pytest.raises(ScenarioError, match=r"has no parameter 'Ixx', .*plant\.ixx_kg_m2") as err:
        load_scenario(path)
    assert "\n" not in str(err.value)


def test_an_unmapped_optional_parameter_is_left_at_the_fmu_start(foreign_fmus) -> None:
    """Without a mapping for h_internal, reset() does not set it: the FMU keeps its own."""
    mapping = {k: v for k, v in _mapping().items() if k != "h_internal"}
    with Plant(fmu_path=foreign_fmus["3.0"], variables=mapping) as plant:
        plant.reset()
        plant.step(np.full(4, VehicleParams().hover_thrust_n / 4))
        assert plant.get("dt_rk4") == 0.001
        assert abs(plant.state().position_m[2]) < 1e-9
        plant.reset()  # a second reset: fmi3Reset, or a fresh instance where it is refused
        assert plant.time_s == 0.0


def _edited(fmu: Path, folder: Path, old: bytes, new: bytes) -> Path:
    """A copy of `fmu` whose model description has `old` replaced by `new`."""
    target = folder / f"Edited{fmu.stem}.fmu"
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(target, "w") as out:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "modelDescription.xml":
                assert old in data
                data = data.replace(old, new)
            out.writestr(item, data)
    return target


@pytest.mark.parametrize("version", ["2.0", "3.0"])
@pytest.mark.parametrize(
    ("old", "new", "words"),
    [
        (
            b'name="body.r[2]"',
            b'name="body.y"',
            r"has no variable 'y' \(mapped to 'body\.r\[2\]'\)",
        ),
        (None, None, r"variable 'r' \(mapped to 'body\.w\[3\]'\) has causality local, .*output"),
        (b"<CoSimulation", b"<ModelExchange", "has no Co-Simulation interface"),
        (
            b'fmiVersion="',
            b'fmiVersion="1',
            r"is an FMI 1\d\.0 FMU; the Plant drives FMI 2\.0 and 3\.0",
        ),
        (None, "type", r"variable 'r' \(mapped to 'body\.w\[3\]'\) is of type Int"),
    ],
    ids=["missing", "causality", "no-cs", "version", "type"],
)
def test_a_wrong_fmu_is_one_line_naming_it_and_the_variable(
    foreign_fmus, tmp_path, version, old, new, words
) -> None:
    fmu = foreign_fmus[version]
    if new == "type":  # body.w[3] an integer, in the element as the tool wrote it
        old, new = _type_edit(fmu)
    elif old is None:  # the causality of body.w[3], in the element as the tool wrote it
        old, new = _causality_edit(fmu)
    wrong = _edited(fmu, tmp_path, old, new)
    with pytest.raises(InputError, match=words) as err:
        check_interface(wrong, _mapping())
    message = str(err.value)
    assert "\n" not in message and str(wrong) in message
    with pytest.raises(InputError):
        Plant(fmu_path=wrong, variables=_mapping()).open()


def _causality_edit(fmu: Path) -> tuple[bytes, bytes]:
    """The opening tag of `body.w[3]` as it stands, and with causality local instead of output."""
    with zipfile.ZipFile(fmu) as archive:
        xml = archive.read("modelDescription.xml")
    start = xml.index(b'name="body.w[3]"')
    begin = xml.rindex(b"<", 0, start)
    end = xml.index(b">", start)
    element = xml[begin:end]
    return element, element.replace(b'causality="output"', b'causality="local"')


def _type_edit(fmu: Path) -> tuple[bytes, bytes]:
    """`body.w[3]` as the tool wrote it, and the same variable declared as an integer."""
    with zipfile.ZipFile(fmu) as archive:
        xml = archive.read("modelDescription.xml")
    start = xml.index(b'name="body.w[3]"')
    begin = xml.rindex(b"<", 0, start)
    if xml[begin:].startswith(b"<Float64"):  # FMI 3.0: the element is the type
        end = xml.index(b">", start) + 1
        element = xml[begin:end]
        return element, element.replace(b"<Float64", b"<Int32", 1)
    end = xml.index(b"</ScalarVariable>", start)  # FMI 2.0: a <Real/> child
    element = xml[begin:end]
    return element, element.replace(b"<Real", b"<Integer", 1)


def test_a_refused_reset_instantiates_the_fmu_afresh(foreign_fmus) -> None:
    """PythonFMU's FMUs accept fmi2Reset/fmi3Reset; one that refuses it (here made to) is freed
    and instantiated again, and flies the same."""
    thrusts = np.array([3.5, 3.4, 3.45, 3.44])
    for version in ("2.0", "3.0"):
        with Plant(fmu_path=foreign_fmus[version], variables=_mapping()) as plant:
            plant.reset()
            first = [plant.step(thrusts).position_m for _ in range(20)]
            name = "fmi3Reset" if version == "3.0" else "fmi2Reset"
            setattr(plant._fmi.slave.dll, name, lambda _component: 3)  # fmi2Error / fmi3Error
            plant.reset()
            again = [plant.step(thrusts).position_m for _ in range(20)]
            np.testing.assert_array_equal(first, again)


def test_a_foreign_fmu_takes_held_steps_one_doStep_each(foreign_fmus) -> None:
    """Only our FMU takes n held steps as one doStep (tests/fmu/test_plant_held_steps.py); of
    another's, nothing says it would be the same, so the Plant makes the n doSteps."""
    thrusts, force = np.array([3.5, 3.4, 3.45, 3.44]), np.array([0.2, -0.1, 0.0])
    for version in ("2.0", "3.0"):
        with Plant(fmu_path=foreign_fmus[version], variables=_mapping(), step_s=0.001) as plant:
            plant.reset()
            single = [plant.step_outputs(thrusts, force).copy() for _ in range(4)][-1]
            plant.reset()
            sizes = do_step_sizes(plant)
            np.testing.assert_array_equal(plant.step_outputs(thrusts, force, 4), single)
            assert sizes == [0.001] * 4


def test_a_step_after_close_fails_without_calling_the_foreign_fmu(foreign_fmus) -> None:
    for version in ("2.0", "3.0"):
        plant = Plant(fmu_path=foreign_fmus[version], variables=_mapping()).open()
        plant.reset()
        plant.close()
        with pytest.raises(PlantError, match="the Plant is closed"):
            plant.step(np.zeros(4))


def test_a_campaign_worker_flies_the_scenario_foreign_fmu(foreign_fmus, tmp_path) -> None:
    """A campaign's scenario with [plant] fmu: the worker opens that FMU (by path), not the kit's,
    and flies as run_flight does."""
    from quadcosim.scenarios.campaign.plan import PlannedFlight
    from quadcosim.scenarios.campaign.rows import finish_row
    from quadcosim.scenarios.executor.flight_worker import FlightWorker
    from quadcosim.scenarios.executor.worker_kit import WorkerKit
    from quadcosim.scenarios.flight.link_model import LinkModel

    scenario = prepare_scenario(_scenario_file(tmp_path, foreign_fmus["3.0"]), duration_s=1.0)
    flight = PlannedFlight(
        key="k",
        scenario_name="figure8",
        controller="pid",
        sample=0,
        seed=0,
        factors={},
        scenario=scenario,
        link=LinkModel(),
    )
    worker = FlightWorker.from_kit(WorkerKit.build())
    try:
        row, _ = worker.fly_for(flight, finish_row)
    finally:
        worker.close()
    assert row["status"] == "completed", row["message"]
    assert row["rmse_m"] == run_flight(scenario, "pid").metrics["rmse_m"]


def test_compare_flies_every_scenario_on_the_plant_fmu(foreign_fmus, tmp_path) -> None:
    """run_compare(plant_fmu=...), what `quadcosim compare --plant-fmu` calls."""
    from quadcosim.scenarios.experiments.compare import run_compare

    path = tmp_path / "mapped.toml"
    base = Path(load_scenario("figure8").source).read_text().split("[plant]")[0]
    path.write_text(f"{base}\n{MAPPING}")
    comparison = run_compare(
        [str(path)], ["pid"], duration_s=1.0, plant_fmu=foreign_fmus["2.0"], stream=None
    )
    (run,) = comparison.runs
    assert run.status == "completed"
    reference = run_flight(prepare_scenario("figure8", duration_s=1.0), "pid")
    assert abs(run.metrics["rmse_m"] - reference.metrics["rmse_m"]) < AGREEMENT_M


@pytest.mark.parametrize(
    ("plant", "words"),
    [
        ('fmu = ""', r"plant\.fmu must be the path of an \.fmu file"),
        ("fmu = 3", r"plant\.fmu must be a string"),
        ('fmu = "nope.fmu"', r"nope\.fmu: no such FMU file"),
        ('fmu = "folder.fmu"', r"folder\.fmu: not a regular file \(an FMU is a zip archive\)"),
        ('fmu = "x.fmu"\n[plant.variables]\npos = "x"', r"unknown key plant\.variables\.pos"),
        ('fmu = "x.fmu"\n[plant.variables]\nx = 1', r"plant\.variables\.x must be a string"),
    ],
)
def test_a_bad_plant_table_is_one_scenario_error(tmp_path, plant, words) -> None:
    (tmp_path / "x.fmu").write_bytes(b"")
    (tmp_path / "folder.fmu").mkdir()  # was "no such FMU file", though it exists
    path = tmp_path / "bad.toml"
    base = Path(load_scenario("figure8").source).read_text().split("[plant]")[0]
    path.write_text(f"{base}\n[plant]\n{plant}\n")
    with pytest.raises(ScenarioError, match=words) as err:
        load_scenario(path)
    assert "\n" not in str(err.value) and str(path) in str(err.value)


@pytest.mark.parametrize(
    ("variables", "words"),
    [
        (
            {"thetaa": "x"},
            r"unknown key plant\.variables\.thetaa = 'x' \(did you mean 'theta'\? known keys: f1",
        ),
        ({"x": 1}, r"plant\.variables\.x must be a string, got 1"),
        ({"x": ["a"]}, r"plant\.variables\.x must be a string, got \['a'\]"),
    ],
)
def test_check_interface_checks_the_mapping_as_a_scenario_does(foreign_fmus, variables, words):
    """The mapping given in Python (Plant(variables=...)) meets the [plant.variables] rules."""
    fmu = foreign_fmus["2.0"]
    with pytest.raises(InputError, match=f"^{re.escape(str(fmu))}: {words}"):
        check_interface(fmu, {**_mapping(), **variables})
    assert check_interface(fmu, _mapping()).names["x"] == "body.r[1]"


def test_a_campaign_flies_every_scenario_on_the_plant_fmu_of_the_flag(
    foreign_fmus, tmp_path, quadcosim_here
):
    """quadcosim campaign run --plant-fmu: the scenarios' mapping, the flag's FMU; the flight
    keys hash the FMU's bytes, so a resume never mixes two plants. The command line in this
    process (tests/scenarios/campaign starts the real executable)."""
    from quadcosim.scenarios.campaign.journal import read_table

    mapped = tmp_path / "mapped.toml"
    base = Path(load_scenario("figure8").source).read_text().split("[plant]")[0]
    mapped.write_text(f"{base}\n{MAPPING}")
    campaign = tmp_path / "c.toml"
    campaign.write_text(
        '[campaign]\nscenarios = ["mapped.toml"]\ncontrollers = ["pid", "parallel"]\n'
        "samples = 2\nduration_s = 1.0\n"
    )
    keys = {}
    for version in ("2.0", "3.0"):
        out = tmp_path / f"campaign-{version}"
        done = quadcosim_here(
            "campaign",
            "run",
            campaign,
            "--out",
            out,
            "--workers",
            "1",
            "--no-report",
            "--plant-fmu",
            foreign_fmus[version],
        )
        assert done.returncode == 0, done.stderr
        table = read_table(out)
        assert table.column("status").to_pylist() == ["completed"] * 4
        keys[version] = set(table.column("key").to_pylist())
    assert not keys["2.0"] & keys["3.0"]
