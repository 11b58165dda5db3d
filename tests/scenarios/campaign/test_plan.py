"""Planning flights: the order, common random numbers, values as flown, keys stable anywhere."""

import dataclasses
import json
import subprocess
import sys

import pytest

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign import plan
from quadcosim.scenarios.campaign.plan import PlannedFlight, plan_flights, source_hash
from quadcosim.scenarios.campaign.sampling import draw_samples, grid_cells
from quadcosim.scenarios.campaign.spec import campaign_from_toml, load_campaign
from quadcosim.scenarios.flight.link_model import LinkModel
from quadcosim.scenarios.spec.dryden import DrydenSpec

CROSSED = """
[campaign]
scenarios = ["figure8", "mismatch"]
controllers = ["pid", "mpc", "parallel"]
samples = 3
duration_s = 2.0
[factors]
"link.delay_steps" = { values = [0, 2] }
"plant.mass_scale" = { uniform = [0.9, 1.1], relative = true }
"plant.inertia_scale" = { values = [1.0, 1.1] }
"""


def planned(text: str = CROSSED) -> tuple:
    spec = campaign_from_toml(text, "crossed.toml")
    return spec, plan_flights(spec, draw_samples(spec))


def test_order_is_scenario_cell_sample_controller() -> None:
    spec, flights = planned()
    assert len(flights) == spec.flights == 2 * 4 * 3 * 3
    expected = [
        (name, cell["link.delay_steps"], cell["plant.inertia_scale"], i, controller)
        for name in spec.scenarios
        for cell in grid_cells(spec)
        for i in range(3)
        for controller in spec.controllers
    ]
    own_inertia = {"figure8": 1.0, "mismatch": 1.0}  # inertia_scale is not relative
    got = [
        (
            f.scenario_name,
            f.factors["link.delay_steps"],
            f.factors["plant.inertia_scale"] / own_inertia[f.scenario_name],
            f.sample,
            f.controller,
        )
        for f in flights
    ]
    assert got == expected
    assert all(isinstance(f, PlannedFlight) for f in flights)


def test_every_controller_and_grid_cell_flies_the_same_samples() -> None:
    spec, flights = planned()
    by_sample: dict = {}
    for f in flights:
        by_sample.setdefault((f.scenario_name, f.sample), []).append(f)
    for group in by_sample.values():
        assert len({f.seed for f in group}) == 1
        assert len({f.factors["plant.mass_scale"] for f in group}) == 1
        assert len({f.scenario.plant.mass_scale for f in group}) == 1
    for i in range(3):
        assert {f.seed for f in flights if f.sample == i} == {i}


def test_values_are_applied_as_flown() -> None:
    spec, flights = planned()
    draws = {s.index: s.values["plant.mass_scale"] for s in draw_samples(spec)}
    for f in flights:
        own = 1.2 if f.scenario_name == "mismatch" else 1.0
        assert f.factors["plant.mass_scale"] == pytest.approx(own * draws[f.sample], rel=1e-15)
        assert f.scenario.plant.mass_scale == f.factors["plant.mass_scale"]
        assert f.scenario.plant.inertia_scale == f.factors["plant.inertia_scale"]
        delay = int(f.factors["link.delay_steps"])
        assert f.link == LinkModel(delay_steps=delay, seed=f.seed)
        assert f.scenario.seed == f.seed and f.scenario.duration_s == 2.0
        assert list(f.factors) == ["link.delay_steps", "plant.mass_scale", "plant.inertia_scale"]
    assert f.scenario.plant_params().mass_kg == pytest.approx(1.4 * f.factors["plant.mass_scale"])


def test_wind_vehicle_and_bound_keys_reach_the_scenario() -> None:
    spec, flights = planned(
        """
[campaign]
scenarios = ["continuous-wind"]
controllers = ["pid"]
samples = 2
[factors]
"disturbance.std_n" = { values = [0.5, 2.0], relative = true }
"plant.arm_length_m" = { values = [0.25] }
"divergence_error_m" = { values = [3.0] }
"link.loss" = { values = [0.1] }
"link.jitter_steps" = { values = [1] }
"""
    )
    assert len(flights) == 4
    for f in flights:
        dryden = [d for d in f.scenario.disturbances if isinstance(d, DrydenSpec)]
        assert dryden[0].std_n == (f.factors["disturbance.std_n"],) * 3
        assert f.scenario.plant_params().arm_length_m == 0.25
        assert f.scenario.divergence_error_m == 3.0
        assert f.link == LinkModel(jitter_steps=1, loss=0.1, seed=f.seed)
    assert sorted({f.factors["disturbance.std_n"] for f in flights}) == [0.25, 1.0]


def test_keys_are_unique_stable_and_the_same_in_another_process() -> None:
    spec, flights = planned()
    keys = [f.key for f in flights]
    assert len(set(keys)) == len(keys)
    assert all(len(k) == 64 and int(k, 16) >= 0 for k in keys)
    assert [f.key for f in plan_flights(spec, draw_samples(spec))] == keys
    smoke = load_campaign("smoke")
    here = [f.key for f in plan_flights(smoke, draw_samples(smoke))]
    code = (
        "import json\n"
        "from quadcosim.scenarios.campaign.spec import load_campaign\n"
        "from quadcosim.scenarios.campaign.sampling import draw_samples\n"
        "from quadcosim.scenarios.campaign.plan import plan_flights\n"
        "s = load_campaign('smoke')\n"
        "print(json.dumps([f.key for f in plan_flights(s, draw_samples(s))]))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    assert json.loads(done.stdout) == here


def test_a_key_changes_with_the_configuration_and_the_code(monkeypatch) -> None:
    smoke = load_campaign("smoke")
    samples = draw_samples(smoke)
    keys = [f.key for f in plan_flights(smoke, samples)]
    longer = dataclasses.replace(smoke, duration_s=3.0)
    assert not set(keys) & {f.key for f in plan_flights(longer, samples)}
    monkeypatch.setattr(plan, "__version__", "99.0")
    assert not set(keys) & {f.key for f in plan_flights(smoke, samples)}
    monkeypatch.undo()
    monkeypatch.setattr(plan, "source_hash", lambda: "0" * 64)
    assert not set(keys) & {f.key for f in plan_flights(smoke, samples)}


def test_the_source_hash_is_computed_once_over_the_packages_sources() -> None:
    digest = source_hash()
    assert len(digest) == 64 and source_hash() is digest
    assert "quadcosim.scenarios" in plan.SOURCE_PACKAGES and ".py" in plan.SOURCE_SUFFIXES


def test_a_draw_outside_the_keys_range_names_file_key_sample_and_value() -> None:
    spec = campaign_from_toml(
        """
[campaign]
scenarios = ["figure8"]
controllers = ["pid"]
samples = 40
[factors]
"plant.mass_scale" = { normal = [0.3, 0.2] }
""",
        "tails.toml",
    )
    with pytest.raises(InputError) as info:
        plan_flights(spec, draw_samples(spec))
    message = str(info.value)
    assert (
        message.startswith('tails.toml: factors."plant.mass_scale" sample ') and "\n" not in message
    )
    assert "on scenario 'figure8' drew " in message and "must be >= 0.1" in message
    bad = next(
        s for s in draw_samples(spec) if s.values["plant.mass_scale"] < 0.1
    )  # the first sample out of range is the one named
    assert f"sample {bad.index} " in message


def test_firmware_is_taken_by_name_and_planned_in_lockstep_beside_ours_in_process() -> None:
    spec, flights = planned(
        CROSSED.replace('["pid", "mpc", "parallel"]', '["pid", "betaflight-pid"]')
    )
    assert {(f.controller, f.transport) for f in flights} == {
        ("pid", "inproc"),
        ("betaflight-pid", "lockstep"),
    }
