"""Campaign files: the typed CampaignSpec and its TOML loader (docs/campaigns.md).

A campaign file has a [campaign] table, declared in CAMPAIGN below, and an optional [factors]
table of dotted keys, each a distribution or grid levels (factors.py)::

    [campaign]
    scenarios   = ["figure8", "my/wind.toml"]   # shipped names or paths relative to this file
    controllers = ["pid", "mpc"]
    samples     = 50

    [factors]
    "plant.mass_scale" = { uniform = [0.9, 1.1], relative = true }
    "link.delay_steps" = { values = [0, 2, 4] }

Every problem raises one CampaignError (an InputError) whose message is a single line naming
the file and the key, before anything flies: campaign_from_toml also loads every scenario and
checks each factor's range against each scenario's own value.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

from quadcosim.errors import InputError
from quadcosim.registry import (
    ALL_CONTROLLER_NAMES,
    FIRMWARE_CONTROLLER_NAMES,
    STEP_IMPLEMENTATIONS,
)
from quadcosim.scenarios.campaign.factors import (
    FLIGHT_COMPUTER_KEY,
    Factor,
    apply_factor_values,
    own_value,
    read_factors,
)
from quadcosim.scenarios.spec.scenario import Scenario, load_scenario
from quadcosim.scenarios.spec.scenario_fields import SCENARIO_LIMITS
from quadcosim.timing.deployment import flight_computer_target
from quadcosim.toml_schema import (
    INTEGER,
    NAMES,
    NUMBER,
    STRING,
    TABLE,
    Count,
    Field,
    Section,
    TomlTable,
    is_toml_path,
    parse_toml,
    read_toml,
    shipped_names,
)

__all__ = [
    "CampaignError",
    "CampaignSpec",
    "Factor",
    "campaign_from_toml",
    "list_campaigns",
    "load_campaign",
]

PACKAGE = "quadcosim.scenarios.campaign"
SHIPPED_FOLDER = "campaigns"
SAMPLING_KINDS = ("grid", "random", "lhs", "sobol")
DEFAULT_SAMPLING = "random"
MAX_SAMPLES = 1_000_000
MAX_FLIGHTS = 1_000_000
"""At most this many flights per campaign (all scenarios, controllers, grid cells, samples)."""
SOBOL_EXTRA_COLUMNS = 2
"""Saltelli's design without second order: N (D + 2) samples for D dimensions."""
CAMPAIGN_FILE = Section((Field("campaign", TABLE), Field("factors", TABLE, None)))
CAMPAIGN = Section(
    (
        Field("description", STRING, "", doc="free text"),
        Field("scenarios", NAMES, doc="shipped names or .toml paths (relative to this file)"),
        Field("controllers", NAMES, choices=ALL_CONTROLLER_NAMES + FIRMWARE_CONTROLLER_NAMES),
        Field("samples", INTEGER, limit=Count(1, MAX_SAMPLES), doc="sobol: a power of 2"),
        Field("sampling", STRING, DEFAULT_SAMPLING, choices=SAMPLING_KINDS),
        Field("duration_s", NUMBER, None, SCENARIO_LIMITS["duration_s"], doc="every scenario's"),
    )
)
"""The [campaign] table (docs/campaigns.md, "The [campaign] table")."""
FACTOR_JSON_KEYS = ("key", "kind", "params", "relative")
"""The keys of one factor in the JSON form (Factor.to_json)."""


class CampaignError(InputError):
    """A campaign file cannot be loaded or is invalid; one line naming the file and the key."""


@dataclass(frozen=True)
class CampaignSpec:
    """A campaign: which scenarios and controllers, how many samples, which factors vary."""

    source: str
    description: str
    scenarios: tuple[str, ...]
    controllers: tuple[str, ...]
    samples: int
    sampling: str
    duration_s: float | None
    factors: tuple[Factor, ...]
    plant_fmu: str | None = None
    """A foreign plant FMU every scenario flies (`campaign run --plant-fmu`); None: each
    scenario's own plant."""
    flight_computer: str | None = None
    """The flight computer every scenario flies on (`campaign run --flight-computer`, as
    Scenario.with_flight_computer holds it); None: each scenario's own."""
    step: str | None = None
    """How every scenario's in-process steps run (`campaign run --step`); None: each
    scenario's own `step`. Not in the campaign's document (to_json): either step flies the
    same flights, so a campaign may be resumed with the other."""

    @property
    def grid_factors(self) -> tuple[Factor, ...]:
        """The factors whose values are grid levels, in file order."""
        return tuple(f for f in self.factors if f.is_grid)

    @property
    def distribution_factors(self) -> tuple[Factor, ...]:
        """The factors drawn per sample, in file order."""
        return tuple(f for f in self.factors if not f.is_grid)

    @property
    def grid_cells(self) -> int:
        """Number of grid level combinations (1 without grid factors)."""
        return math.prod(len(f.params) for f in self.grid_factors)

    @property
    def samples_per_cell(self) -> int:
        """Samples each scenario x controller x grid cell flies: `samples`, or for sobol
        N (D + 2) with D the distribution factors plus the seed."""
        if self.sampling == "sobol":
            return self.samples * (len(self.distribution_factors) + 1 + SOBOL_EXTRA_COLUMNS)
        return self.samples

    @property
    def flights(self) -> int:
        """Number of flights of the whole campaign."""
        cells = len(self.scenarios) * len(self.controllers) * self.grid_cells
        return cells * self.samples_per_cell

    def scenario_location(self, name: str) -> str:
        """Where scenario `name` loads from: a shipped name as it is, a relative path relative
        to the campaign file's folder."""
        pseudo = self.source.startswith("<") and self.source.endswith(">")
        if not is_toml_path(name) or Path(name).is_absolute() or pseudo:
            return name
        return str(Path(self.source).parent / name)

    def load_scenario(self, name: str) -> Scenario:
        """Scenario `name` of this campaign, its duration overridden by duration_s if set."""
        scenario = (
            load_scenario(self.scenario_location(name))
            .with_plant_fmu(self.plant_fmu)
            .with_flight_computer(self.flight_computer)
            .with_step(self.step)
        )
        if self.duration_s is not None:
            scenario = scenario.with_duration(self.duration_s)
        return scenario

    def to_json(self) -> dict[str, Any]:
        """A plain JSON-able dict; from_json rebuilds the spec from it."""
        document = {
            "source": self.source,
            "description": self.description,
            "scenarios": list(self.scenarios),
            "controllers": list(self.controllers),
            "samples": self.samples,
            "sampling": self.sampling,
            "duration_s": self.duration_s,
            "factors": [f.to_json() for f in self.factors],
        }
        if self.plant_fmu is not None:
            document["plant_fmu"] = self.plant_fmu
        if self.flight_computer is not None:
            document["flight_computer"] = self.flight_computer
        return document

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> CampaignSpec:
        """The spec of a to_json dict, checked as a file is (but the scenarios are not loaded
        again: plan_flights checks every value it flies)."""
        source = data.get("source", "<campaign.json>") if isinstance(data, Mapping) else None
        if not isinstance(source, str):
            raise CampaignError(
                f"a campaign document must be an object with a source, got {data!r}"
            )
        document = TomlTable(data, source, error=CampaignError)
        document.allow(("source", *CAMPAIGN.names, "factors", "plant_fmu", "flight_computer"))
        campaign = {k: data[k] for k in CAMPAIGN.names if data.get(k) is not None}
        factors = data.get("factors", [])
        if not (isinstance(factors, list) and all(isinstance(f, Mapping) for f in factors)):
            document.fail("factors", "must be a list of objects", factors)
        table: dict[str, Any] = {}
        for item in factors:
            TomlTable(item, source, "factors[]", CampaignError).allow(FACTOR_JSON_KEYS)
            key, kind = item.get("key"), item.get("kind")
            if not isinstance(key, str) or not isinstance(kind, str):
                raise CampaignError(f"{source}: factors[] needs a key and a kind, got {item!r}")
            table[key] = {kind: item.get("params"), "relative": item.get("relative", False)}
        spec = _parse({"campaign": campaign, "factors": table}, source)
        spec = spec.with_plant_fmu(data.get("plant_fmu"))
        return spec.with_flight_computer(data.get("flight_computer"))

    def with_plant_fmu(self, fmu_path: str | os.PathLike[str] | None) -> CampaignSpec:
        """A copy whose scenarios all fly the plant FMU at `fmu_path`; None: unchanged."""
        if fmu_path is None:
            return self
        return replace(self, plant_fmu=str(Path(fmu_path).absolute()))

    def with_flight_computer(self, target: str | os.PathLike[str] | None) -> CampaignSpec:
        """A copy whose scenarios all fly on flight computer `target` (checked); None:
        unchanged."""
        if target is None:
            return self
        if any(f.key == FLIGHT_COMPUTER_KEY for f in self.factors):
            raise CampaignError(
                f"{self.source}: the campaign varies {FLIGHT_COMPUTER_KEY} as a factor; "
                "--flight-computer cannot choose it too"
            )
        try:
            return replace(self, flight_computer=flight_computer_target(target))
        except InputError as error:
            raise CampaignError(f"{self.source}: {error}") from None

    def with_step(self, step: str | None) -> CampaignSpec:
        """A copy whose scenarios' in-process steps all run `step` (--step,
        registry.STEP_IMPLEMENTATIONS); None: unchanged."""
        if step is None:
            return self
        if step not in STEP_IMPLEMENTATIONS:
            raise CampaignError(
                f"{self.source}: step must be one of {', '.join(STEP_IMPLEMENTATIONS)}, "
                f"got {step!r}"
            )
        return replace(self, step=step)

    def with_samples(self, samples: int) -> CampaignSpec:
        """A copy flying `samples` samples (checked as campaign.samples is)."""
        spec = replace(self, samples=samples)
        _check_samples(spec)
        return spec


# ------------------------------------------------------------------------------- loading


def list_campaigns() -> tuple[str, ...]:
    """Names of the shipped campaign files, sorted."""
    return shipped_names(resources.files(PACKAGE).joinpath(SHIPPED_FOLDER))


def load_campaign(path: str | os.PathLike[str]) -> CampaignSpec:
    """A campaign file by path, or a shipped one by bare name (e.g. "latency"); checked in full
    (scenarios loaded, ranges against each scenario's own values) before anything flies."""
    shipped = resources.files(PACKAGE).joinpath(SHIPPED_FOLDER)
    source, _, text = read_toml(path, shipped, "campaign", CampaignError)
    return campaign_from_toml(text, source)


def campaign_from_toml(text: str, source: str = "<string>") -> CampaignSpec:
    """Parse and check campaign TOML text; `source` names it in messages (and relative scenario
    paths are relative to its folder)."""
    spec = _parse(parse_toml(text, source, CampaignError), source)
    check_scenarios(spec)
    return spec


# ------------------------------------------------------------------------------- parsing


def _parse(data: Mapping[str, Any], source: str) -> CampaignSpec:
    document = TomlTable(data, source, error=CampaignError)
    document.allow(CAMPAIGN_FILE.names)
    if "campaign" not in data:
        raise CampaignError(f"{source}: a [campaign] table is required")
    campaign = document.get(CAMPAIGN_FILE["campaign"]).read(CAMPAIGN)
    factors = document.get(CAMPAIGN_FILE["factors"])
    spec = CampaignSpec(
        source=source,
        factors=() if factors is None else read_factors(factors),
        **campaign,
    )
    if spec.sampling == "grid" and spec.distribution_factors:
        factor = spec.distribution_factors[0]
        document.fail(
            factor.where,
            'must be grid levels ({ values = [...] }) with sampling = "grid"',
            factor.kind,
        )
    _check_samples(spec)
    return spec


def _check_samples(spec: CampaignSpec) -> None:
    """campaign.samples: an integer in range, a power of 2 for sobol, not too many flights."""
    table = TomlTable({"samples": spec.samples}, spec.source, "campaign", CampaignError)
    samples = table.get(CAMPAIGN["samples"])
    if spec.sampling == "sobol" and samples & (samples - 1):
        table.fail(
            "samples",
            'must be a power of 2 with sampling = "sobol" (Saltelli\'s design; the campaign '
            "then flies N (D + 2) samples)",
            samples,
        )
    if spec.flights > MAX_FLIGHTS:
        table.fail(
            "samples",
            f"gives {spec.flights} flights, more than a campaign may fly ({MAX_FLIGHTS})",
            samples,
        )


def check_scenarios(spec: CampaignSpec) -> None:
    """Load every scenario of `spec` and check the duration and each factor's range (relative
    factors against the scenario's own value) on it: CampaignError naming file and key."""
    source, campaign = spec.source, TomlTable({}, spec.source, "campaign", CampaignError)
    for name in spec.scenarios:
        try:
            scenario = load_scenario(spec.scenario_location(name))
        except InputError as exc:
            raise CampaignError(f"{source}: campaign.scenarios: {exc}") from None
        if spec.duration_s is not None:
            try:
                scenario = scenario.with_duration(spec.duration_s)
            except InputError:
                campaign.fail(
                    "duration_s",
                    f"must be a whole number of control periods of scenario {name!r} "
                    f"({scenario.control_period_s:g} s)",
                    spec.duration_s,
                )
        for factor in spec.factors:
            if factor.target.link or factor.target.names:  # no scenario value to check
                continue
            where = factor.where
            try:
                own = own_value(scenario, factor.key)
            except ValueError as exc:
                raise CampaignError(f"{source}: {where} on scenario {name!r}: {exc}") from None
            for value in factor.probe_values():
                flown = own * value if factor.relative else value
                rule = factor.target.limit.violation(flown)
                if rule is None:
                    try:
                        apply_factor_values(scenario, {factor.key: flown})
                    except ValueError as exc:
                        rule = str(exc)
                if rule is not None:
                    probe = factor.probe_name(value)
                    how = f" (relative to its {own:g}: {flown:g})" if factor.relative else ""
                    raise CampaignError(
                        f"{source}: {where} {probe} {value:g} on scenario {name!r}{how}: {rule}"
                    )
