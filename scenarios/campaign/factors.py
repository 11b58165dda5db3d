"""A campaign's factors: the keys it may vary, the [factors] table read into Factors, and what
each key changes on a scenario (docs/campaigns.md, "Factors" and "Factor keys")."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from quadcosim.limits import Limit
from quadcosim.registry import CATEGORICAL_FACTORS, FLIGHT_COMPUTER_NAMES
from quadcosim.scenarios.flight.link_model import INTEGER_FIELDS, LINK_LIMITS, LinkModel
from quadcosim.scenarios.spec.dryden import DrydenSpec
from quadcosim.scenarios.spec.scenario import PlantOverrides, Scenario
from quadcosim.scenarios.spec.scenario_fields import SCENARIO_LIMITS
from quadcosim.toml_schema import BOOLEAN, NUMBERS, Field, Section, TomlTable, known_names
from quadcosim.vehicle import VehicleParams

DISTRIBUTION_KINDS = ("uniform", "normal", "loguniform", "integers")
GRID_KIND = "values"
FACTOR_KINDS = (*DISTRIBUTION_KINDS, GRID_KIND)
MAX_LEVELS = 1_000
FACTOR = Section(
    (
        Field("uniform", NUMBERS, None, doc="[low, high]: drawn uniformly, low < high"),
        Field("normal", NUMBERS, None, doc="[mean, std]: drawn from a normal, std > 0"),
        Field("loguniform", NUMBERS, None, doc="[low, high]: log drawn uniformly, 0 < low"),
        Field("integers", NUMBERS, None, doc="[low, high]: whole numbers, each equally likely"),
        Field(GRID_KIND, NUMBERS, None, doc=f"grid levels: 1 to {MAX_LEVELS} distinct numbers"),
        Field("relative", BOOLEAN, False, doc="multiplies the scenario's own value"),
    )
)
"""One factor's table, e.g. { uniform = [0.9, 1.1], relative = true }: exactly one kind."""
SCENARIO_KEYS = ("divergence_error_m", "plant.mass_scale", "plant.inertia_scale")
FLIGHT_COMPUTER_KEY = "flight_computer"
"""The categorical factor (registry.CATEGORICAL_FACTORS): grid levels that name shipped flight
computers, stored in the flights table as each name's index in FLIGHT_COMPUTER_NAMES."""
PLANT_FIELD_KEYS = tuple(f"plant.{name}" for name in VehicleParams.field_names())
DRYDEN_KEY = "disturbance.std_n"


@dataclass(frozen=True)
class FactorTarget:
    """What a factor key may take: its valid range, whole numbers only, a link key."""

    limit: Limit
    integer: bool = False
    link: bool = False
    names: tuple[str, ...] = ()
    """A categorical key's levels by name: level i is names[i] (the file gives the names)."""


FACTOR_TARGETS: dict[str, FactorTarget] = {
    **{key: FactorTarget(SCENARIO_LIMITS[key]) for key in (*SCENARIO_KEYS, *PLANT_FIELD_KEYS)},
    DRYDEN_KEY: FactorTarget(SCENARIO_LIMITS[DRYDEN_KEY]),
    **{
        f"link.{name}": FactorTarget(limit, integer=name in INTEGER_FIELDS, link=True)
        for name, limit in LINK_LIMITS.items()
    },
    **{
        key: FactorTarget(Limit(0, len(names) - 1), integer=True, names=names)
        for key, names in CATEGORICAL_FACTORS.items()
    },
}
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

    @property
    def where(self) -> str:
        """The factor's key as messages name it: factors."plant.mass_scale"."""
        return f"factors.{_quoted(self.key)}"

    def probe_values(self) -> tuple[float, ...]:
        """The values checked against the key's range when the file loads: both bounds of a
        range, the mean of a normal (its draws are checked as they are planned), every level."""
        return self.params[:1] if self.kind == "normal" else self.params

    def probe_name(self, value: float) -> str:
        """What a probe value is, for messages: "uniform low", "normal mean", "level"."""
        if self.kind == "normal":
            return "normal mean"
        if self.kind == GRID_KIND:
            return "level"
        return f"{self.kind} {'low' if value == self.params[0] else 'high'}"

    def to_json(self) -> dict[str, Any]:
        return {
            "key": self.key,
            "kind": self.kind,
            "params": list(self.params),
            "relative": self.relative,
        }


# ------------------------------------------------------------------------------- reading


def read_factors(factors: TomlTable) -> tuple[Factor, ...]:
    """The Factors of a [factors] table, in file order; keys quoted ("plant.mass_scale" =
    {...}) or nested ([factors.plant] mass_scale = {...}) alike."""
    entries = _flat(factors.data)
    keys = [key for key, _ in entries]
    for key in keys:
        if keys.count(key) > 1:
            raise factors.error(f"{factors.source}: {factors.key(_quoted(key))} is given twice")
    return tuple(_factor(factors, key, entry) for key, entry in entries)


def _flat(table: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for name, value in table.items():
        key = f"{prefix}.{name}" if prefix else name
        is_nested = isinstance(value, Mapping) and not any(k in value for k in FACTOR.names)
        if is_nested and value and key not in FACTOR_TARGETS:
            out.extend(_flat(value, key))
        else:
            out.append((key, value))
    return out


def _quoted(key: str) -> str:
    return f'"{key}"'


def _factor(factors: TomlTable, key: str, entry: object) -> Factor:
    where = _quoted(key)
    if key not in FACTOR_TARGETS:
        raise factors.error(
            f"{factors.source}: unknown factor key {key!r} ({known_names(key, FACTOR_TARGETS)})"
        )
    if not isinstance(entry, Mapping):
        factors.fail(where, "must be a table such as { uniform = [0.9, 1.1] }", entry)
    table = TomlTable(entry, factors.source, factors.key(where), factors.error)
    if FACTOR_TARGETS[key].names:
        table = _named_levels(table, FACTOR_TARGETS[key].names)
    values = table.read(FACTOR)
    kinds = [kind for kind in FACTOR_KINDS if values[kind] is not None]
    if len(kinds) != 1:
        factors.fail(where, f"must give exactly one of {', '.join(FACTOR_KINDS)}", dict(entry))
    factor = Factor(key, kinds[0], values[kinds[0]], values["relative"])
    _check_params(table, factor)
    if factor.target.integer and factor.kind not in (GRID_KIND, "integers"):
        factors.fail(where, "is a whole number of steps: give values or integers", factor.kind)
    if factor.target.integer and not all(p.is_integer() for p in factor.params):
        table.fail(factor.kind, "must be whole numbers of steps", table.data[factor.kind])
    if factor.target.link and factor.relative:
        table.fail(
            "relative", "is not possible for a link key (no scenario value to multiply)", True
        )
    if not factor.relative:
        for value in factor.probe_values():
            if (rule := factor.target.limit.violation(value)) is not None:
                factors.fail(where, f"{factor.probe_name(value)} {rule}", value)
    return factor


def _named_levels(table: TomlTable, names: tuple[str, ...]) -> TomlTable:
    """A categorical factor's table with its named levels as their indices in `names`
    (levels given as indices, as campaign.json stores them, pass as they are)."""
    table.allow((GRID_KIND, "relative"))
    if table.data.get("relative", False) is not False:
        table.fail("relative", "is not possible for a categorical key", table.data["relative"])
    levels = table.data.get(GRID_KIND)
    if not isinstance(levels, list):
        table.fail(GRID_KIND, f"must list levels by name ({', '.join(names)})", levels)
    indices = []
    for level in levels:
        if isinstance(level, str):
            if level not in names:
                table.fail(GRID_KIND, f"must name levels among {', '.join(names)}", level)
            level = names.index(level)
        indices.append(level)
    return TomlTable({GRID_KIND: indices}, table.source, table.path, table.error)


def _check_params(table: TomlTable, factor: Factor) -> None:
    """The rules of a distribution's parameters or of grid levels."""
    kind, params, raw = factor.kind, factor.params, table.data[factor.kind]
    if kind in ("uniform", "loguniform", "integers"):
        if len(params) != 2 or not params[0] < params[1]:
            table.fail(kind, "must be [low, high] with low < high", raw)
        if kind == "loguniform" and not params[0] > 0.0:
            table.fail(kind, "must have low > 0", raw)
        if kind == "integers" and not all(p.is_integer() for p in params):
            table.fail(kind, "must be whole numbers", raw)
    elif kind == "normal":
        if len(params) != 2 or not params[1] > 0.0:
            table.fail(kind, "must be [mean, std] with std > 0", raw)
    else:
        if not 1 <= len(params) <= MAX_LEVELS:
            table.fail(kind, f"must list 1 to {MAX_LEVELS} levels", raw)
        if len(set(params)) != len(params):
            table.fail(kind, "must not list a level twice", raw)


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
    if key == DRYDEN_KEY:
        std = _dryden(scenario)[1].std_n
        return float(std[0])
    if key.startswith("link."):
        return float(getattr(LinkModel(), key.removeprefix("link.")))
    if key == FLIGHT_COMPUTER_KEY:
        raise ValueError(f"{key} is categorical: it has no value to multiply")
    raise ValueError(f"unknown factor key {key!r}")


def _dryden(scenario: Scenario) -> tuple[int, DrydenSpec]:
    found = [(i, d) for i, d in enumerate(scenario.disturbances) if isinstance(d, DrydenSpec)]
    if len(found) != 1:
        raise ValueError(
            f"{DRYDEN_KEY} needs exactly one dryden disturbance, the scenario has {len(found)}"
        )
    index, dryden = found[0]
    if len(set(dryden.std_n)) != 1:
        raise ValueError(f"{DRYDEN_KEY} needs the same std_n on every axis, got {dryden.std_n!r}")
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
    if FLIGHT_COMPUTER_KEY in values:
        target = FLIGHT_COMPUTER_NAMES[int(values[FLIGHT_COMPUTER_KEY])]
        changes["flight_computer"] = replace(scenario.flight_computer, target=target)
    if DRYDEN_KEY in values:
        index, dryden = _dryden(scenario)
        disturbances = list(scenario.disturbances)
        disturbances[index] = replace(dryden, std_n=float(values[DRYDEN_KEY]))
        changes["disturbances"] = tuple(disturbances)
    return replace(scenario, **changes) if changes else scenario


def link_from_values(values: Mapping[str, float], seed: int) -> LinkModel:
    """The LinkModel of the link.* factor values (none: no impairment), seeded with `seed`."""
    fields = {k.removeprefix("link."): v for k, v in values.items() if k.startswith("link.")}
    for name in INTEGER_FIELDS:
        if name in fields:
            fields[name] = int(round(fields[name]))
    return LinkModel(**fields, seed=seed)
