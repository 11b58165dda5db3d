"""Campaign files: the shipped campaigns, the schema, and one clear line per mistake."""

import json
import os
from pathlib import Path

import pytest

from quadcosim.errors import InputError
from quadcosim.registry import ALL_CONTROLLER_NAMES, CONTROLLER_NAMES, PAPER_SCENARIOS
from quadcosim.scenarios.campaign.factors import FACTOR_TARGETS
from quadcosim.scenarios.campaign.spec import (
    CampaignSpec,
    Factor,
    campaign_from_toml,
    list_campaigns,
    load_campaign,
)

HEAD = """
[campaign]
scenarios = ["figure8", "mismatch"]
controllers = ["pid", "mpc"]
samples = 4
"""


def write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def load_error(tmp_path: Path, text: str) -> str:
    """The message of the InputError the file raises: one line starting with the file."""
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load_campaign(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message, message
    return message.removeprefix(f"{path}: ")


def with_factor(line: str, head: str = HEAD) -> str:
    return f"{head}\n[factors]\n{line}\n"


def test_the_shipped_campaigns_load() -> None:
    assert {"paper-monte-carlo", "latency", "smoke"} <= set(list_campaigns())
    paper = load_campaign("paper-monte-carlo")
    assert paper.scenarios == PAPER_SCENARIOS and paper.controllers == ALL_CONTROLLER_NAMES
    assert (paper.samples, paper.sampling, paper.duration_s) == (50, "random", None)
    assert {f.key: (f.kind, f.relative) for f in paper.factors} == {
        "plant.mass_scale": ("uniform", True),
        "plant.inertia_scale": ("normal", True),
    }
    assert paper.flights == 4 * 7 * 50
    latency = load_campaign("latency")
    assert latency.scenarios == ("figure8",) and latency.controllers == CONTROLLER_NAMES
    delay = next(f for f in latency.factors if f.key == "link.delay_steps")
    assert delay.is_grid and delay.params == tuple(float(d) for d in range(7))
    assert latency.samples == 20 and latency.flights == 7 * 4 * 20
    smoke = load_campaign("smoke")
    assert (len(smoke.scenarios), len(smoke.controllers), smoke.samples) == (2, 2, 3)
    assert smoke.duration_s == 2.0 and smoke.flights == 12


def test_a_shipped_campaign_loads_by_path_as_by_name() -> None:
    by_name = load_campaign("smoke")
    by_path = load_campaign(Path(by_name.source))
    assert by_path == by_name


def test_the_json_form_rebuilds_the_spec() -> None:
    for name in list_campaigns():
        spec = load_campaign(name)
        document = json.loads(json.dumps(spec.to_json()))
        assert CampaignSpec.from_json(document) == spec


def test_from_json_checks_like_a_file() -> None:
    document = load_campaign("smoke").to_json()
    document["samples"] = 0
    with pytest.raises(InputError, match="campaign.samples"):
        CampaignSpec.from_json(document)
    document = load_campaign("smoke").to_json() | {"extra": 1}
    with pytest.raises(InputError, match="unknown key extra"):
        CampaignSpec.from_json(document)


def test_with_samples_changes_only_the_count_and_checks_it() -> None:
    spec = load_campaign("smoke")
    more = spec.with_samples(40)
    assert more.samples == 40 and more.factors == spec.factors
    with pytest.raises(InputError, match="campaign.samples"):
        spec.with_samples(0)


def test_defaults_and_nested_factor_tables(tmp_path) -> None:
    quoted = load_campaign(
        write(tmp_path, with_factor('"plant.mass_scale" = { uniform = [0.9, 1.1] }'), "a.toml")
    )
    nested = load_campaign(
        write(tmp_path, f"{HEAD}\n[factors.plant]\nmass_scale = {{ uniform = [0.9, 1.1] }}\n")
    )
    assert quoted.factors == nested.factors == (Factor("plant.mass_scale", "uniform", (0.9, 1.1)),)
    assert (quoted.sampling, quoted.description, quoted.duration_s) == ("random", "", None)


def test_a_relative_scenario_path_is_relative_to_the_campaign_file(tmp_path, monkeypatch) -> None:
    folder = tmp_path / "study"
    folder.mkdir()
    scenario = Path(load_campaign("smoke").load_scenario("figure8").source).read_text()
    write(folder, scenario.replace("duration_s = 20.0", "duration_s = 3.0"), "short8.toml")
    path = write(
        folder,
        '[campaign]\nscenarios = ["short8.toml"]\ncontrollers = ["pid"]\nsamples = 1\n',
        "c.toml",
    )
    monkeypatch.chdir(tmp_path)
    spec = load_campaign(Path("study") / "c.toml")
    assert spec.scenarios == ("short8.toml",)
    assert spec.load_scenario("short8.toml").duration_s == 3.0
    assert Path(spec.scenario_location("short8.toml")).resolve() == (folder / "short8.toml")
    assert path.exists()


def test_every_factor_key_has_a_range() -> None:
    assert {
        "plant.mass_scale",
        "plant.inertia_scale",
        "plant.mass_kg",
        "divergence_error_m",
    } <= set(FACTOR_TARGETS)
    assert {"link.delay_steps", "link.jitter_steps", "link.loss", "disturbance.std_n"} <= set(
        FACTOR_TARGETS
    )
    assert FACTOR_TARGETS["link.delay_steps"].integer and FACTOR_TARGETS["link.loss"].link
    assert FACTOR_TARGETS["link.delay_steps"].limit.high == 100


FACTOR_ERRORS = [
    ('"plant.mas_scale" = { uniform = [0.9, 1.1] }', "unknown factor key 'plant.mas_scale'"),
    ('"plant.mass_scale" = 1.1', 'factors."plant.mass_scale" must be a table'),
    ('"plant.mass_scale" = { uniform = [0.9, 1.1], normal = [1, 0.1] }', "exactly one of"),
    ('"plant.mass_scale" = { relative = true }', "exactly one of"),
    ('"plant.mass_scale" = { uniform = [0.9, 1.1], spread = 2 }', "unknown key"),
    ('"plant.mass_scale" = { uniform = [1.2, 0.8] }', "low < high"),
    ('"plant.mass_scale" = { uniform = [1.0, 1.0] }', "low < high"),
    ('"plant.mass_scale" = { uniform = [0.9] }', "low < high"),
    ('"plant.mass_scale" = { normal = [1.0, 0.0] }', "std > 0"),
    ('"plant.mass_scale" = { normal = [1.0, -0.1] }', "std > 0"),
    ('"plant.mass_scale" = { values = [] }', "levels"),
    ('"plant.mass_scale" = { values = [1.0, 1.0] }', "twice"),
    ('"plant.mass_scale" = { values = ["a"] }', "finite numbers"),
    ('"plant.mass_scale" = { uniform = [true, 2] }', "finite numbers"),
    ('"plant.mass_scale" = { uniform = "0.9..1.1" }', "finite numbers"),
    ('"plant.mass_scale" = { loguniform = [0.0, 1.1] }', "low > 0"),
    ('"plant.mass_scale" = { integers = [1, 2.5] }', "whole numbers"),
    ('"plant.mass_scale" = { uniform = [0.9, 1.1], relative = "yes" }', "true or false"),
    ('"plant.mass_scale" = { uniform = [0.9, 12.0] }', "uniform high must be <= 10"),
    ('"plant.mass_scale" = { uniform = [0.01, 1.0] }', "uniform low must be >= 0.1"),
    ('"plant.mass_scale" = { normal = [20.0, 0.1] }', "normal mean must be <= 10"),
    ('"plant.mass_scale" = { values = [1.0, 0.0] }', "level must be >= 0.1"),
    ('"plant.mass_kg" = { uniform = [0.01, 1.0] }', "must be >= 0.05 kg"),
    ('"link.delay_steps" = { uniform = [0, 4] }', "whole number of steps"),
    ('"link.delay_steps" = { values = [0, 1.5] }', "whole numbers of steps"),
    ('"link.delay_steps" = { values = [0, 101] }', "level must be <= 100 steps"),
    ('"link.jitter_steps" = { integers = [-1, 2] }', "must be >= 0"),
    ('"link.loss" = { uniform = [0.0, 1.5] }', "uniform high must be <= 1"),
    ('"link.loss" = { uniform = [0.0, 0.1], relative = true }', "not possible for a link key"),
    ('"divergence_error_m" = { values = [0.0, 5.0] }', "level must be > 0"),
]


def test_an_unknown_factor_key_names_the_closest_one(tmp_path) -> None:
    message = load_error(tmp_path, with_factor('"plant.mas_scale" = { uniform = [0.9, 1.1] }'))
    assert "unknown factor key 'plant.mas_scale' (did you mean 'plant.mass_scale'? known" in message
    message = load_error(tmp_path, with_factor('"plant.mass_scale" = { unifrom = [0.9, 1.1] }'))
    assert 'unknown key factors."plant.mass_scale".unifrom = [0.9, 1.1] (did you mean' in message


@pytest.mark.parametrize(("line", "expected"), FACTOR_ERRORS)
def test_a_bad_factor_is_one_line_naming_the_file_and_key(tmp_path, line, expected) -> None:
    message = load_error(tmp_path, with_factor(line))
    assert expected in message
    assert line.split(" = ")[0].strip('"') in message


ONE = "[campaign]\nscenarios = ['figure8']\ncontrollers = ['pid']\n"
DELAYS = "[0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10]"
CAMPAIGN_ERRORS = [
    (ONE + "sample = 4\n", "unknown key campaign.sample"),
    (ONE, "campaign.samples is required"),
    (ONE + "samples = 0\n", "campaign.samples must be in [1"),
    (ONE + "samples = 2.5\n", "campaign.samples must be an integer"),
    (ONE + "samples = 10000000\n", "campaign.samples must be in"),
    (ONE + "samples = 2\nsampling = 'mc'\n", "campaign.sampling must be one of"),
    (ONE.replace("'pid'", "'pdi'") + "samples = 2\n", "campaign.controllers must name pid"),
    (
        ONE.replace("'pid'", "'pid', 'pid'") + "samples = 2\n",
        "campaign.controllers must not name anything twice",
    ),
    (ONE.replace("'figure8'", "") + "samples = 2\n", "campaign.scenarios must be a non-empty"),
    ("[campaign]\ncontrollers = ['pid']\nsamples = 2\n", "campaign.scenarios is required"),
    (
        ONE.replace("figure8", "figure9") + "samples = 2\n",
        "campaign.scenarios: unknown scenario 'figure9'",
    ),
    (ONE.replace("figure8", "nowhere/x.toml") + "samples = 2\n", "campaign.scenarios: "),
    (
        ONE + "samples = 2\nduration_s = 2.005\n",
        "campaign.duration_s must be a whole number of control periods of scenario 'figure8'",
    ),
    (ONE + "samples = 2\nduration_s = -1\n", "campaign.duration_s must be > 0"),
    (ONE + "samples = 2\ndescription = 3\n", "campaign.description must be a string"),
    (ONE + "samples = 6\nsampling = 'sobol'\n", "campaign.samples must be a power of 2"),
    (ONE + "samples = 1\n[other]\n", "unknown key other"),
    ("[factors]\n", "a [campaign] table is required"),
    ("campaign = 3\n", "campaign must be a table, got 3"),
    ("[campaign]\nscenarios = ['figure8'\n", "invalid TOML"),
    (
        ONE + "samples = 2\nsampling = 'grid'\n"
        "[factors]\n'plant.mass_scale' = { uniform = [0.9, 1.1] }\n",
        'factors."plant.mass_scale" must be grid levels',
    ),
    (
        ONE + f"samples = 1000\n[factors]\n'link.delay_steps' = {{ values = {DELAYS} }}\n"
        f"'link.jitter_steps' = {{ values = {DELAYS} }}\n"
        "'link.loss' = { values = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9] }\n",
        "more than a campaign may fly",
    ),
]


@pytest.mark.parametrize(("text", "expected"), CAMPAIGN_ERRORS)
def test_a_bad_campaign_table_is_one_line_naming_the_file_and_key(tmp_path, text, expected) -> None:
    assert expected in load_error(tmp_path, text)


SCENARIO_ERRORS = [
    # relative: fine on figure8 (own 1.0), out of range on mismatch (own 1.2)
    (
        '"plant.mass_scale" = { uniform = [0.5, 9.0], relative = true }',
        "uniform high 9 on scenario 'mismatch' (relative to its 1.2: 10.8): must be <= 10",
    ),
    # mismatch sets mass_scale, which cannot be combined with mass_kg
    ('"plant.mass_kg" = { uniform = [1.3, 1.5] }', "on scenario 'mismatch'"),
    # neither scenario has a Dryden disturbance to set
    ('"disturbance.std_n" = { uniform = [0.1, 0.5] }', "exactly one dryden disturbance"),
]


@pytest.mark.parametrize(("line", "expected"), SCENARIO_ERRORS)
def test_a_factor_is_checked_on_every_scenario(tmp_path, line, expected) -> None:
    message = load_error(tmp_path, with_factor(line))
    assert expected in message and line.split(" = ")[0] in message


def test_a_file_that_cannot_be_read_is_one_line(tmp_path) -> None:
    for path, expected in (
        (tmp_path / "missing.toml", "no such campaign file"),
        (tmp_path, "not a regular file"),
    ):
        with pytest.raises(InputError, match=expected):
            load_campaign(path)
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe[campaign]")
    with pytest.raises(InputError, match="not UTF-8"):
        load_campaign(binary)
    with pytest.raises(InputError, match="unknown campaign 'nothing'"):
        load_campaign("nothing")


def test_campaign_from_toml_names_its_source() -> None:
    with pytest.raises(InputError, match=r"^here: campaign.samples"):
        campaign_from_toml(HEAD.replace("samples = 4", "samples = -4"), "here")
    spec = campaign_from_toml(HEAD, os.path.join("x", "y.toml"))
    assert spec.source == os.path.join("x", "y.toml")


def test_step_is_every_scenarios_and_not_part_of_the_campaign() -> None:
    """`campaign run --step` flies every scenario so; a campaign is the same either way (resume
    with the other), and an unknown step is refused naming the file."""
    spec = campaign_from_toml(HEAD, "c.toml")
    python = spec.with_step("python")
    assert {python.load_scenario(name).step for name in python.scenarios} == {"python"}
    assert {spec.load_scenario(name).step for name in spec.scenarios} == {"compiled"}
    assert python.to_json() == spec.to_json()
    with pytest.raises(InputError, match="c.toml: step must be one of compiled, python"):
        spec.with_step("cython")
