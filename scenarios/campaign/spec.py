"""Campaign files: the typed CampaignSpec, its TOML loader, and what each factor key changes.

A campaign file (TOML; schema and rules in docs/campaigns.md, "Campaign files")::

    [campaign]
    description = "text"                         # optional
    scenarios   = ["figure8", "my/wind.toml"]    # required: shipped names or .toml paths
                                                 # (a relative path is relative to this file)
    controllers = ["pid", "mpc"]                 # required: registry.ALL_CONTROLLER_NAMES
    samples     = 50                             # required int >= 1 (sobol: a power of 2)
    sampling    = "random"                       # optional: grid | random | lhs | sobol
    duration_s  = 20.0                           # optional: every scenario's duration

    [factors]                                    # optional; dotted keys (FACTOR_TARGETS)
    "plant.mass_scale"  = { uniform = [0.9, 1.1], relative = true }
    "link.delay_steps"  = { values = [0, 2, 4] }

Distributions: uniform = [low, high], normal = [mean, std], loguniform = [low, high] (0 < low),
integers = [low, high] (inclusive, whole numbers); values = [v1, v2, ...] are grid levels.
Every problem raises one CampaignError (an InputError) whose message is a single line naming
the file and the key, before anything flies: campaign_from_toml also loads every scenario and
checks each factor's range against each scenario's own value.
"""

from __future__ import annotations

import math
import os
import stat
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

from quadcosim.errors import InputError
from quadcosim.limits import Limit
from quadcosim.registry import ALL_CONTROLLER_NAMES
from quadcosim.scenarios.config import PlantOverrides, Scenario, load_scenario
from quadcosim.scenarios.dryden import DrydenSpec
from quadcosim.scenarios.limits import SCENARIO_LIMITS
from quadcosim.scenarios.link_model import INTEGER_FIELDS, LINK_LIMITS, LinkModel
from quadcosim.vehicle import VEHICLE_LIMITS, VehicleParams

__all__ = [
    "CampaignError",
    "CampaignSpec",
    "Factor",
    "FACTOR_TARGETS",
    "apply_factor_values",
    "campaign_from_toml",
    "link_from_values",
    "list_campaigns",
    "load_campaign",
    "own_value",
]

PACKAGE = "quadcosim.scenarios.campaign"
SHIPPED_FOLDER = "campaigns"
SAMPLING_KINDS = ("grid", "random", "lhs", "sobol")
DEFAULT_SAMPLING = "random"
DISTRIBUTION_KINDS = ("uniform", "normal", "loguniform", "integers")
GRID_KIND = "values"
FACTOR_KINDS = (*DISTRIBUTION_KINDS, GRID_KIND)
CAMPAIGN_KEYS = ("description", "scenarios", "controllers", "samples", "sampling", "duration_s")
MAX_CAMPAIGN_BYTES = 1 << 20
MAX_SAMPLES = 1_000_000
MAX_LEVELS = 1_000
MAX_FLIGHTS = 1_000_000
"""At most this many flights per campaign (all scenarios, controllers, grid cells, samples)."""
SOBOL_EXTRA_COLUMNS = 2
"""Saltelli's design without second order: N (D + 2) samples for D dimensions."""


class CampaignError(InputError):
    """A campaign file cannot be loaded or is invalid; one line naming the file and the key."""


@dataclass(frozen=True)
class FactorTarget:
    """What a factor key may take: its valid range, whole numbers only, a link key."""

    limit: Limit
    integer: bool = False
    link: bool = False


def _targets() -> dict[str, FactorTarget]:
    targets = {
        "divergence_error_m": FactorTarget(SCENARIO_LIMITS["divergence_error_m"]),
        "plant.mass_scale": FactorTarget(SCENARIO_LIMITS["plant.mass_scale"]),
        "plant.inertia_scale": FactorTarget(SCENARIO_LIMITS["plant.inertia_scale"]),
    }
    targets.update({f"plant.{name}": FactorTarget(lim) for name, lim in VEHICLE_LIMITS.items()})
    targets["disturbance.std_n"] = FactorTarget(SCENARIO_LIMITS["disturbance.std_n"])
    for name, limit in LINK_LIMITS.items():
        targets[f"link.{name}"] = FactorTarget(limit, integer=name in INTEGER_FIELDS, link=True)
    return targets


FACTOR_TARGETS: dict[str, FactorTarget] = _targets()
"""Every key a campaign may vary -> its range (docs/campaigns.md, "Factor keys")."""


@dataclass(frozen=True)
class Factor:
    """One varied key: a distribution drawn per sample, or grid levels ("values").

    params: uniform / loguniform / integers (low, high); normal (mean, std); values the levels.
    relative: the value multiplies the scenario's own value instead of replacing it.
    """

    key: str
    kind: str
    params: tuple[float, ...]
    relative: bool = False

    @property
    def is_grid(self) -> bool:
        """Whether the factor's values are grid levels, crossed with the samples."""
        return self.kind == GRID_KIND

    @property
    def target(self) -> FactorTarget:
        return FACTOR_TARGETS[self.key]

    def probe_values(self) -> tuple[float, ...]:
        """The values checked against the key's range when the file loads: both bounds of a
        range, the mean of a normal (its draws are checked as they are planned), every level."""
        return self.params[:1] if self.kind == "normal" else self.params

    def to_json(self) -> dict[str, Any]:
        return {
            "key": self.key,
            "kind": self.kind,
            "params": list(self.params),
            "relative": self.relative,
        }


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
        if not _is_path(name) or Path(name).is_absolute() or _is_pseudo(self.source):
            return name
        return str(Path(self.source).parent / name)

    def load_scenario(self, name: str) -> Scenario:
        """Scenario `name` of this campaign, its duration overridden by duration_s if set."""
        scenario = load_scenario(self.scenario_location(name)).with_plant_fmu(self.plant_fmu)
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
        keys = ("source", "description", "scenarios", "controllers", "samples", "sampling")
        _allow(source, "", data, (*keys, "duration_s", "factors", "plant_fmu"))
        campaign = {k: data[k] for k in keys[1:] + ("duration_s",) if data.get(k) is not None}
        factors = data.get("factors", [])
        if not (isinstance(factors, list) and all(isinstance(f, Mapping) for f in factors)):
            raise CampaignError(f"{source}: factors must be a list of objects, got {factors!r}")
        table: dict[str, Any] = {}
        for item in factors:
            _allow(source, "factors[]", item, ("key", "kind", "params", "relative"))
            key, kind = item.get("key"), item.get("kind")
            if not isinstance(key, str) or not isinstance(kind, str):
                raise CampaignError(f"{source}: factors[] needs a key and a kind, got {item!r}")
            table[key] = {kind: item.get("params"), "relative": item.get("relative", False)}
        spec = _parse({"campaign": campaign, "factors": table}, source)
        return spec.with_plant_fmu(data.get("plant_fmu"))

    def with_plant_fmu(self, fmu_path: str | os.PathLike[str] | None) -> CampaignSpec:
        """A copy whose scenarios all fly the plant FMU at `fmu_path`; None: unchanged."""
        if fmu_path is None:
            return self
        return replace(self, plant_fmu=str(Path(fmu_path).absolute()))

    def with_samples(self, samples: int) -> CampaignSpec:
        """A copy flying `samples` samples (checked as campaign.samples is)."""
        spec = replace(self, samples=samples)
        _check_samples(spec)
        return spec


# ------------------------------------------------------------------------------- loading


def list_campaigns() -> tuple[str, ...]:
    """Names of the shipped campaign files, sorted."""
    folder = resources.files(PACKAGE).joinpath(SHIPPED_FOLDER)
    return tuple(
        sorted(f.name.removesuffix(".toml") for f in folder.iterdir() if f.name.endswith(".toml"))
    )


def load_campaign(path: str | os.PathLike[str]) -> CampaignSpec:
    """A campaign file by path, or a shipped one by bare name (e.g. "latency"); checked in full
    (scenarios loaded, ranges against each scenario's own values) before anything flies."""
    text = os.fspath(path)
    if isinstance(path, os.PathLike) or _is_path(text):
        data = _read_file(Path(text))
        source = text
    else:
        resource = resources.files(PACKAGE).joinpath(SHIPPED_FOLDER, f"{text}.toml")
        if not text or not resource.is_file():
            raise CampaignError(
                f"unknown campaign {text!r}: expected one of {', '.join(list_campaigns())} "
                "or a path to a .toml file"
            )
        source, data = str(resource), resource.read_bytes()
    try:
        return campaign_from_toml(data.decode("utf-8"), source)
    except UnicodeDecodeError as exc:
        raise CampaignError(f"{source}: not UTF-8 ({exc.reason} at byte {exc.start})") from None


def campaign_from_toml(text: str, source: str = "<string>") -> CampaignSpec:
    """Parse and check campaign TOML text; `source` names it in messages (and relative scenario
    paths are relative to its folder)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"{source}: invalid TOML: {exc}") from None
    except RecursionError:
        raise CampaignError(f"{source}: invalid TOML: nested too deeply") from None
    spec = _parse(data, source)
    check_scenarios(spec)
    return spec


def _is_path(text: str) -> bool:
    return "/" in text or os.sep in text or text.endswith(".toml")


def _is_pseudo(source: str) -> bool:
    return source.startswith("<") and source.endswith(">")


def _read_file(path: Path) -> bytes:
    """A regular file (never a FIFO or a device) of at most MAX_CAMPAIGN_BYTES."""
    try:
        status = path.stat()
    except FileNotFoundError:
        raise CampaignError(f"{path}: no such campaign file") from None
    except OSError as exc:
        raise CampaignError(f"{path}: cannot read the file ({exc.strerror})") from None
    if not stat.S_ISREG(status.st_mode):
        raise CampaignError(f"{path}: not a regular file (a campaign is a .toml file)")
    if status.st_size > MAX_CAMPAIGN_BYTES:
        raise CampaignError(
            f"{path}: {status.st_size} bytes, more than a campaign file may have "
            f"({MAX_CAMPAIGN_BYTES} bytes)"
        )
    try:
        with path.open("rb") as stream:
            return stream.read(MAX_CAMPAIGN_BYTES + 1)[:MAX_CAMPAIGN_BYTES]
    except OSError as exc:
        raise CampaignError(f"{path}: cannot read the file ({exc.strerror})") from None


# ------------------------------------------------------------------------------- parsing


def _fail(source: str, key: str, rule: str, value: object) -> CampaignError:
    return CampaignError(f"{source}: {key} {rule}, got {value!r}")


def _allow(source: str, path: str, table: Mapping[str, Any], names: tuple[str, ...]) -> None:
    for name, value in table.items():
        if name not in names:
            where = f"{path}.{name}" if path else name
            raise CampaignError(
                f"{source}: unknown key {where} = {value!r} (known keys: {', '.join(names)})"
            )


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _parse(data: Mapping[str, Any], source: str) -> CampaignSpec:
    _allow(source, "", data, ("campaign", "factors"))
    campaign = data.get("campaign")
    if not isinstance(campaign, Mapping):
        raise CampaignError(f"{source}: a [campaign] table is required")
    _allow(source, "campaign", campaign, CAMPAIGN_KEYS)
    description = campaign.get("description", "")
    if not isinstance(description, str):
        raise _fail(source, "campaign.description", "must be a string", description)
    sampling = campaign.get("sampling", DEFAULT_SAMPLING)
    if sampling not in SAMPLING_KINDS:
        raise _fail(
            source, "campaign.sampling", f"must be one of {', '.join(SAMPLING_KINDS)}", sampling
        )
    duration_s = campaign.get("duration_s")
    if duration_s is not None:
        if not _is_number(duration_s):
            raise _fail(source, "campaign.duration_s", "must be a finite number", duration_s)
        if (rule := SCENARIO_LIMITS["duration_s"].violation(float(duration_s))) is not None:
            raise _fail(source, "campaign.duration_s", rule, duration_s)
        duration_s = float(duration_s)
    factors = tuple(
        _factor(source, key, table) for key, table in _flat_factors(source, data.get("factors", {}))
    )
    spec = CampaignSpec(
        source=source,
        description=description,
        scenarios=_names(source, "campaign.scenarios", campaign.get("scenarios")),
        controllers=_names(source, "campaign.controllers", campaign.get("controllers")),
        samples=campaign.get("samples"),
        sampling=sampling,
        duration_s=duration_s,
        factors=factors,
    )
    for name in spec.controllers:
        if name not in ALL_CONTROLLER_NAMES:
            raise _fail(
                source, "campaign.controllers", f"must name {', '.join(ALL_CONTROLLER_NAMES)}", name
            )
    if sampling == "grid" and spec.distribution_factors:
        raise _fail(
            source,
            f'factors."{spec.distribution_factors[0].key}"',
            'must be grid levels ({ values = [...] }) with sampling = "grid"',
            spec.distribution_factors[0].kind,
        )
    _check_samples(spec)
    return spec


def _names(source: str, key: str, value: object) -> tuple[str, ...]:
    if value is None:
        raise CampaignError(f"{source}: {key} is required but missing")
    if not (
        isinstance(value, list | tuple) and value and all(isinstance(v, str) and v for v in value)
    ):
        raise _fail(source, key, "must be a non-empty list of names", value)
    if len(set(value)) != len(value):
        raise _fail(source, key, "must not name anything twice", value)
    return tuple(value)


def _check_samples(spec: CampaignSpec) -> None:
    samples, source = spec.samples, spec.source
    if samples is None:
        raise CampaignError(f"{source}: campaign.samples is required but missing")
    if isinstance(samples, bool) or not isinstance(samples, int):
        raise _fail(source, "campaign.samples", "must be an integer", samples)
    if not 1 <= samples <= MAX_SAMPLES:
        raise _fail(source, "campaign.samples", f"must be in [1, {MAX_SAMPLES}]", samples)
    if spec.sampling == "sobol" and samples & (samples - 1):
        raise _fail(
            source,
            "campaign.samples",
            'must be a power of 2 with sampling = "sobol" (Saltelli\'s design; the campaign '
            "then flies N (D + 2) samples)",
            samples,
        )
    if spec.flights > MAX_FLIGHTS:
        raise _fail(
            source,
            "campaign.samples",
            f"gives {spec.flights} flights, more than a campaign may fly ({MAX_FLIGHTS})",
            samples,
        )


def _flat_factors(source: str, table: object, prefix: str = "") -> list[tuple[str, Any]]:
    """(dotted key, factor table) of [factors], quoted ("plant.mass_scale" = {...}) or nested
    ([factors.plant] mass_scale = {...}) alike."""
    if not isinstance(table, Mapping):
        raise _fail(source, prefix or "factors", "must be a table", table)
    out: list[tuple[str, Any]] = []
    for name, value in table.items():
        key = f"{prefix}.{name}" if prefix else name
        is_nested = isinstance(value, Mapping) and not any(
            k in value for k in (*FACTOR_KINDS, "relative")
        )
        if is_nested and value and key not in FACTOR_TARGETS:
            out.extend(_flat_factors(source, value, key))
        else:
            out.append((key, value))
    keys = [k for k, _ in out]
    for key in keys:
        if keys.count(key) > 1:
            raise CampaignError(f'{source}: factors."{key}" is given twice')
    return out


def _factor(source: str, key: str, table: object) -> Factor:
    where = f'factors."{key}"'
    if key not in FACTOR_TARGETS:
        raise CampaignError(
            f"{source}: unknown factor key {key!r} (known keys: {', '.join(FACTOR_TARGETS)})"
        )
    target = FACTOR_TARGETS[key]
    if not isinstance(table, Mapping):
        raise _fail(source, where, "must be a table such as { uniform = [0.9, 1.1] }", table)
    _allow(source, where, table, (*FACTOR_KINDS, "relative"))
    kinds = [k for k in FACTOR_KINDS if k in table]
    if len(kinds) != 1:
        raise _fail(
            source, where, f"must give exactly one of {', '.join(FACTOR_KINDS)}", dict(table)
        )
    kind = kinds[0]
    relative = table.get("relative", False)
    if not isinstance(relative, bool):
        raise _fail(source, f"{where}.relative", "must be true or false", relative)
    raw = table[kind]
    if not (isinstance(raw, list | tuple) and all(_is_number(v) for v in raw)):
        raise _fail(source, f"{where}.{kind}", "must be a list of finite numbers", raw)
    params = tuple(float(v) for v in raw)
    if kind in ("uniform", "loguniform", "integers"):
        if len(params) != 2 or not params[0] < params[1]:
            raise _fail(source, f"{where}.{kind}", "must be [low, high] with low < high", raw)
        if kind == "loguniform" and not params[0] > 0.0:
            raise _fail(source, f"{where}.{kind}", "must have low > 0", raw)
        if kind == "integers" and not all(p.is_integer() for p in params):
            raise _fail(source, f"{where}.{kind}", "must be whole numbers", raw)
    elif kind == "normal":
        if len(params) != 2 or not params[1] > 0.0:
            raise _fail(source, f"{where}.normal", "must be [mean, std] with std > 0", raw)
    else:
        if not 1 <= len(params) <= MAX_LEVELS:
            raise _fail(source, f"{where}.values", f"must list 1 to {MAX_LEVELS} levels", raw)
        if len(set(params)) != len(params):
            raise _fail(source, f"{where}.values", "must not list a level twice", raw)
    if target.integer:
        if kind not in ("values", "integers"):
            raise _fail(source, where, "is a whole number of steps: give values or integers", kind)
        if not all(p.is_integer() for p in params):
            raise _fail(source, f"{where}.{kind}", "must be whole numbers of steps", raw)
    if target.link and relative:
        raise _fail(
            source,
            f"{where}.relative",
            "is not possible for a link key (no scenario value to multiply)",
            relative,
        )
    factor = Factor(key, kind, params, relative)
    if not relative:
        for value in factor.probe_values():
            if (rule := target.limit.violation(value)) is not None:
                raise _fail(source, where, f"{_probe_name(factor, value)} {rule}", value)
    return factor


def _probe_name(factor: Factor, value: float) -> str:
    if factor.kind == "normal":
        return "normal mean"
    if factor.kind == "values":
        return "level"
    return f"{factor.kind} {'low' if value == factor.params[0] else 'high'}"


def check_scenarios(spec: CampaignSpec) -> None:
    """Load every scenario of `spec` and check the duration and each factor's range (relative
    factors against the scenario's own value) on it: CampaignError naming file and key."""
    source = spec.source
    for name in spec.scenarios:
        try:
            scenario = load_scenario(spec.scenario_location(name))
        except InputError as exc:
            raise CampaignError(f"{source}: campaign.scenarios: {exc}") from None
        if spec.duration_s is not None:
            try:
                scenario = scenario.with_duration(spec.duration_s)
            except InputError:
                raise _fail(
                    source,
                    "campaign.duration_s",
                    f"must be a whole number of control periods of scenario {name!r} "
                    f"({scenario.control_period_s:g} s)",
                    spec.duration_s,
                ) from None
        for factor in spec.factors:
            if factor.target.link:
                continue
            where = f'factors."{factor.key}"'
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
                    probe = _probe_name(factor, value)
                    how = f" (relative to its {own:g}: {flown:g})" if factor.relative else ""
                    raise CampaignError(
                        f"{source}: {where} {probe} {value:g} on scenario {name!r}{how}: {rule}"
                    )


# ------------------------------------------------------------------- what a factor changes


def own_value(scenario: Scenario, key: str) -> float:
    """The scenario's own value of factor `key` (what relative = true multiplies).

    ValueError when the scenario has no single such value (disturbance.std_n needs exactly one
    Dryden disturbance with the same std_n on every axis).
    """
    if key == "divergence_error_m":
        return float(scenario.divergence_error_m)
    if key in ("plant.mass_scale", "plant.inertia_scale"):
        return float(getattr(scenario.plant, key.removeprefix("plant.")))
    if key.startswith("plant."):
        name = key.removeprefix("plant.")
        return float(dict(scenario.plant.values).get(name, getattr(VehicleParams(), name)))
    if key == "disturbance.std_n":
        std = _dryden(scenario)[1].std_n
        return float(std[0])
    if key.startswith("link."):
        return float(getattr(LinkModel(), key.removeprefix("link.")))
    raise ValueError(f"unknown factor key {key!r}")


def _dryden(scenario: Scenario) -> tuple[int, DrydenSpec]:
    found = [(i, d) for i, d in enumerate(scenario.disturbances) if isinstance(d, DrydenSpec)]
    if len(found) != 1:
        raise ValueError(
            f"disturbance.std_n needs exactly one dryden disturbance, the scenario has {len(found)}"
        )
    index, dryden = found[0]
    if len(set(dryden.std_n)) != 1:
        raise ValueError(
            f"disturbance.std_n needs the same std_n on every axis, got {dryden.std_n!r}"
        )
    return index, dryden


def apply_factor_values(scenario: Scenario, values: Mapping[str, float]) -> Scenario:
    """`scenario` with the factor values (as flown, relative ones already multiplied out) set;
    link.* keys are left to link_from_values. ValueError (InputError for VehicleParams' and the
    scenario's own checks) when the result is not a valid scenario."""
    changes: dict[str, Any] = {}
    plant = {k.removeprefix("plant."): v for k, v in values.items() if k.startswith("plant.")}
    if plant:
        fields = dict(scenario.plant.values)
        fields.update({k: float(v) for k, v in plant.items() if k in VehicleParams.field_names()})
        overrides = PlantOverrides(
            values=tuple(fields.items()),
            mass_scale=float(plant.get("mass_scale", scenario.plant.mass_scale)),
            inertia_scale=float(plant.get("inertia_scale", scenario.plant.inertia_scale)),
        )
        overrides.apply()  # VehicleParams' own range checks
        changes["plant"] = overrides
    if "divergence_error_m" in values:
        changes["divergence_error_m"] = float(values["divergence_error_m"])
    if "disturbance.std_n" in values:
        index, dryden = _dryden(scenario)
        disturbances = list(scenario.disturbances)
        disturbances[index] = replace(dryden, std_n=float(values["disturbance.std_n"]))
        changes["disturbances"] = tuple(disturbances)
    return replace(scenario, **changes) if changes else scenario


def link_from_values(values: Mapping[str, float], seed: int) -> LinkModel:
    """The LinkModel of the link.* factor values (none: no impairment), seeded with `seed`."""
    fields = {k.removeprefix("link."): v for k, v in values.items() if k.startswith("link.")}
    for name in INTEGER_FIELDS:
        if name in fields:
            fields[name] = int(round(fields[name]))
    return LinkModel(**fields, seed=seed)
