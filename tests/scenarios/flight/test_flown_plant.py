"""result.json's "plant": which FMU flew, by path and content hash, ours or given."""

import hashlib

from quadcosim.fmu.build import ensure_fmu
from quadcosim.scenarios.experiments.run import prepare_scenario, run_flight
from quadcosim.scenarios.flight.flown_plant import plant_identity


def sha256(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_our_fmu_is_named_by_its_cache_entry_and_its_bytes() -> None:
    ours = ensure_fmu()
    assert plant_identity(None) == {
        "fmu": str(ours.resolve()),
        "sha256": sha256(ours),
        "ours": True,
    }


def test_a_given_fmu_is_hashed_by_its_bytes_not_its_path(tmp_path) -> None:
    given = tmp_path / "Given.fmu"
    given.write_bytes(ensure_fmu().read_bytes())
    before = plant_identity(given)
    assert before == {"fmu": str(given.resolve()), "sha256": sha256(given), "ours": False}
    given.write_bytes(given.read_bytes() + b"\0")  # rebuilt in place: same path, other bytes
    assert plant_identity(given)["sha256"] != before["sha256"]


def test_a_flight_records_the_fmu_it_was_given(tmp_path) -> None:
    given = tmp_path / "Quadrotor.fmu"
    given.write_bytes(ensure_fmu().read_bytes())
    scenario = prepare_scenario("hover", duration_s=0.05)
    assert run_flight(scenario, "pid").plant == plant_identity(None)
    assert run_flight(scenario, "pid", fmu_path=given).plant == plant_identity(given)
    on_flag = prepare_scenario("hover", duration_s=0.05, plant_fmu=given)
    assert run_flight(on_flag, "pid").plant == plant_identity(given)
