"""Scenario files: one clear error per mistake, naming the file, the key and the value."""

import math
from pathlib import Path

import pytest
from scenario_texts import BASE, write

from quadcosim.scenarios.spec.scenario import (
    ScenarioError,
    load_scenario,
    scenario_from_toml,
)
from quadcosim.scenarios.spec.scenario_fields import SCENARIO_LIMITS


def load_error(tmp_path: Path, text: str) -> str:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    return message.removeprefix(f"{path}: ")


def test_exact_message_for_a_negative_duration(tmp_path: Path) -> None:
    path = write(tmp_path, BASE.replace("20.0", "-3.0"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value) == f"{path}: duration_s must be > 0, got -3.0"
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (BASE + "speed = 3\n", "unknown key trajectory.speed = 3"),
        ("colour = 'red'\n" + BASE, "unknown key colour = 'red'"),
        (
            BASE + "[[disturbance]]\nkind = 'constant'\nforce_n = [0, 0, 0]\n"
            "[[disturbance]]\nkind = 'pulse'\nforce_n = [1, 0, 0]\nstart_s = 1\nduration_s = 1\n"
            "strength = 2\n",
            "unknown key disturbance[1].strength = 2",
        ),
        (BASE + "[plant]\nmasss_kg = 2.0\n", "unknown key plant.masss_kg = 2.0"),
        (BASE + "[initial_state]\nposition = [0, 0, 1]\n", "unknown key initial_state.position"),
    ],
)
def test_unknown_keys_at_every_level(tmp_path: Path, text: str, expected: str) -> None:
    assert load_error(tmp_path, text).startswith(expected)


def test_an_unknown_key_names_the_closest_known_one(tmp_path: Path) -> None:
    message = load_error(tmp_path, BASE + "[plant]\nmasss_kg = 2.0\n")
    assert message.startswith("unknown key plant.masss_kg = 2.0 (did you mean 'mass_kg'? known")
    assert "did you mean" not in load_error(tmp_path, BASE + "speed = 3\n")


def test_a_kind_that_is_not_a_string_names_the_choices(tmp_path: Path) -> None:
    text = BASE.replace('"lissajous"', "3")
    assert (
        load_error(tmp_path, text)
        == "trajectory.kind must be one of lissajous, circle, hover, got 3"
    )


def test_plant_overrides_in_code_keep_the_files_range() -> None:
    from quadcosim.scenarios.spec.scenario import PlantOverrides

    assert PlantOverrides(mass_scale=0.1).mass_scale == 0.1
    with pytest.raises(ValueError, match=r"^mass_scale must be >= 0.1, got 0.05$"):
        PlantOverrides(mass_scale=0.05)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (BASE.replace("20.0", '"20"'), "duration_s must be a finite number, got '20'"),
        (BASE.replace("20.0", "true"), "duration_s must be a finite number, got True"),
        (BASE.replace("20.0", "inf"), "duration_s must be a finite number, got inf"),
        (
            BASE + "center_m = [0, 0]\n",
            "trajectory.center_m must be a list of 3 finite numbers, got [0, 0]",
        ),
        (BASE + "center_m = [0, 'a', 1]\n", "trajectory.center_m must be a list of 3 finite"),
        (BASE + "yaw_rad = '0'\n", "trajectory.yaw_rad must be a finite number, got '0'"),
        ("seed = 1.5\n" + BASE, "seed must be an integer, got 1.5"),
        ("description = 3\n" + BASE, "description must be a string, got 3"),
        (
            "trajectory = 3\nduration_s = 1.0\ncontrol_period_s = 0.01\n",
            "trajectory must be a table, got 3",
        ),
        (BASE + "[disturbance]\nkind = 'pulse'\n", "disturbance must be an array of tables"),
        (
            BASE.replace('"lissajous"', '"spiral"'),
            "trajectory.kind must be one of lissajous, circle, hover, got 'spiral'",
        ),
        (
            BASE + "[[disturbance]]\nkind = 'gust'\n",
            "disturbance[0].kind must be one of pulse, constant, dryden, got 'gust'",
        ),
    ],
)
def test_wrong_types(tmp_path: Path, text: str, expected: str) -> None:
    assert load_error(tmp_path, text).startswith(expected)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (BASE.replace("control_period_s = 0.01\n", ""), "control_period_s is required but missing"),
        (BASE.replace("duration_s = 20.0\n", ""), "duration_s is required but missing"),
        ("duration_s = 1.0\ncontrol_period_s = 0.01\n", "trajectory is required but missing"),
        (BASE.replace('kind = "lissajous"\n', ""), "trajectory.kind is required but missing"),
        (
            BASE + "[[disturbance]]\nkind = 'pulse'\nstart_s = 8.0\nduration_s = 0.5\n",
            "disturbance[0].force_n is required but missing",
        ),
        (
            BASE + "[[disturbance]]\nkind = 'constant'\n",
            "disturbance[0].force_n is required but missing",
        ),
    ],
)
def test_missing_required_keys(tmp_path: Path, text: str, expected: str) -> None:
    assert load_error(tmp_path, text) == expected


DRYDEN = (
    "[[disturbance]]\nkind = 'constant'\nforce_n = [0, 0, 0]\n[[disturbance]]\nkind = 'dryden'\n"
)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (BASE.replace("0.01", "0.0"), "control_period_s must be > 0, got 0.0"),
        (BASE.replace("0.01", "-0.01"), "control_period_s must be > 0, got -0.01"),
        (BASE.replace("20.0", "20.005"), "duration_s must be a whole multiple of control_period_s"),
        (BASE.replace("20.0", "0.004"), "duration_s must be a whole multiple of control_period_s"),
        ("seed = -1\n" + BASE, "seed must be an integer >= 0, got -1"),
        (BASE + DRYDEN + "std_n = -0.5\n", "disturbance[1].std_n must be >= 0, got -0.5"),
        (BASE + DRYDEN + "std_n = [0.5, -0.5, 0.5]\n", "disturbance[1].std_n must be >= 0"),
        (
            BASE + DRYDEN + "airspeed_m_s = 0\n",
            "disturbance[1].airspeed_m_s must be >= 0.1 m/s, got 0.0",
        ),
        (BASE + DRYDEN + "altitude_m = 0\n", "disturbance[1].altitude_m must be > 0"),
        (
            BASE + DRYDEN + "altitude_m = 2\nscale_length_m = [1, 1, 1]\n",
            "disturbance[1].altitude_m cannot be given together with scale_length_m, got 2",
        ),
        (
            BASE + DRYDEN + "scale_length_m = [1, 0, 1]\n",
            "disturbance[1].scale_length_m must be >= 0.1 m, got [1, 0, 1]",
        ),
        (
            BASE
            + "[[disturbance]]\nkind = 'pulse'\nforce_n = [1, 0, 0]\nstart_s = 8\nduration_s = 0\n",
            "disturbance[0].duration_s must be > 0, got 0.0",
        ),
        (
            BASE
            + "[[disturbance]]\nkind = 'pulse'\nforce_n = [1, 0, 0]\n"
            + "start_s = -1\nduration_s = 1\n",
            "disturbance[0].start_s must be >= 0, got -1.0",
        ),
        (BASE + "[plant]\nmass_kg = 0.0\n", "plant.mass_kg must be >= 0.05 kg, got 0.0"),
        (
            BASE + "[plant]\nixx_kg_m2 = -0.01\n",
            "plant.ixx_kg_m2 must be >= 1e-06 kg m^2, got -0.01",
        ),
        (BASE + "[plant]\nmass_scale = 0\n", "plant.mass_scale must be >= 0.1, got 0.0"),
        (
            BASE + "[plant]\nmass_scale = 1.2\nmass_kg = 1.5\n",
            "plant.mass_scale cannot be combined with mass_kg, got 1.2",
        ),
        (
            BASE + "[plant]\ninertia_scale = 1.1\nizz_kg_m2 = 0.05\n",
            "plant.inertia_scale cannot be combined with",
        ),
        (BASE + "amplitude_m = [1, -1, 0]\n", "trajectory.amplitude_m must be >= 0"),
        (
            BASE.replace('"lissajous"', '"circle"') + "radius_m = 0\n",
            "trajectory.radius_m must be > 0, got 0.0",
        ),
    ],
)
def test_out_of_range_values(tmp_path: Path, text: str, expected: str) -> None:
    assert load_error(tmp_path, text).startswith(expected)


def test_toml_syntax_error_names_the_file_and_line(tmp_path: Path) -> None:
    message = load_error(tmp_path, "duration_s = = 3\n" + BASE)
    assert message.startswith("invalid TOML: ") and "line" in message


def test_missing_file_and_unknown_name(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(ScenarioError, match=f"^{missing}: no such scenario file$"):
        load_scenario(missing)
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario("does/not/exist")
    with pytest.raises(ScenarioError, match="unknown scenario 'figure9': expected one of .*8"):
        load_scenario("figure9")
    with pytest.raises(ScenarioError, match="unknown scenario ''"):
        load_scenario("")


def test_non_utf8_file(tmp_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes(b"description = '\xe9'\n")
    with pytest.raises(ScenarioError, match="not UTF-8"):
        load_scenario(path)


def test_names_with_a_toml_suffix_are_paths(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    write(tmp_path, BASE, name="local.toml")
    assert load_scenario("local.toml").name == "local"
    with pytest.raises(ScenarioError, match="^figure8.toml: no such scenario file$"):
        load_scenario("figure8.toml")


def test_errors_are_value_errors_on_one_line() -> None:
    assert issubclass(ScenarioError, ValueError)
    with pytest.raises(ValueError):
        scenario_from_toml(
            "duration_s = nan\ncontrol_period_s = 0.01\n[trajectory]\nkind = 'hover'\n"
        )
    assert math.isfinite(load_scenario("hover").duration_s)


def test_the_limits_table_in_the_docs_is_the_one_the_loader_checks() -> None:
    from quadcosim.scenarios.spec.scenario_fields import markdown_table

    docs = (Path(__file__).resolve().parents[3] / "docs" / "scenarios.md").read_text("utf-8")
    table = docs.split("<!-- limits -->\n", 1)[1].split("\n<!-- /limits -->", 1)[0]
    assert table == markdown_table()


@pytest.mark.parametrize("key", sorted(SCENARIO_LIMITS))
def test_every_limit_is_enforced_at_load(tmp_path, key) -> None:
    """A value just past the upper bound of each limited key is one error naming that key."""
    limit = SCENARIO_LIMITS[key]
    too_big = limit.high * 2 + 1
    section, _, name = key.rpartition(".")
    text = _scenario_with(section, name, too_big)
    path = tmp_path / "limit.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert f"{name} must be <=" in str(info.value) and str(path) in str(info.value)


VECTOR_KEYS = set(
    "center_m amplitude_m angular_rate_rad_s phase_rad position_m force_n scale_length_m "
    "velocity_m_s euler_rad body_rates_rad_s".split()
)


def _scenario_with(section: str, name: str, value: float) -> str:
    """A valid scenario whose `section.name` is `value` (a vector key gets it in x)."""
    number = f"[{value!r}, 0, 0]" if name in VECTOR_KEYS else repr(value)
    top = {"duration_s": "1.0", "control_period_s": "0.01"}
    if not section:
        top[name] = number
    lines = [f"{k} = {v}" for k, v in top.items()]
    trajectory = {"radius_m": "circle", "position_m": "hover"}.get(name, "lissajous")
    lines += ["[trajectory]", f'kind = "{trajectory}"']
    if section == "trajectory":
        lines.append(f"{name} = {number}")
    if section == "disturbance":
        kind = {"force_n": "constant", "start_s": "pulse", "duration_s": "pulse"}.get(
            name, "dryden"
        )
        lines += ["[[disturbance]]", f'kind = "{kind}"']
        if kind == "pulse":
            pulse = {"force_n": "[1, 0, 0]", "start_s": "0.5", "duration_s": "0.1", name: number}
            lines += [f"{k} = {v}" for k, v in pulse.items()]
        else:
            lines.append(f"{name} = {number}")
    if section in ("plant", "initial_state", "flight_computer", "home"):
        lines += [f"[{section}]", f"{name} = {number}"]
    return "\n".join(lines) + "\n"


def test_an_unknown_step_is_refused_naming_the_key(tmp_path: Path) -> None:
    message = load_error(tmp_path, "step = 'cython'\n" + BASE)
    assert message.startswith("step must be one of"), message
    assert "'cython'" in message
    assert load_scenario(write(tmp_path, "step = 'python'\n" + BASE)).step == "python"
    assert load_scenario(write(tmp_path, BASE)).step == "compiled"
