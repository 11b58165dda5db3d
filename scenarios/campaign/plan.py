"""A campaign's flights: each one's resolved Scenario, link model, factor values and key.

Order: scenario, then grid cell (the first grid factor varying slowest), then sample, then
controller, so every controller flies the same samples one after another. A flight's key is
the SHA-256 over canonical JSON lines of everything that decides its row: the package version
and source_hash(), the scenario as the campaign loads it (every field but its source path, the
duration override applied), the sample, its seed, the factor values as flown and the link model
(which with the code determine the resolved scenario), and the controller. The same spec gives
the same keys in any process, and a change to the code gives new ones (so --resume never mixes
versions).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from dataclasses import dataclass
from importlib import import_module
from pathlib import Path
from typing import Any

import numpy as np

from quadcosim import __version__
from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.factors import apply_factor_values, link_from_values, own_value
from quadcosim.scenarios.campaign.sampling import Sample, grid_cells
from quadcosim.scenarios.campaign.spec import CampaignError, CampaignSpec
from quadcosim.scenarios.executor.flight_spec import FlightSpec, transport_for
from quadcosim.scenarios.spec.scenario import Scenario

__all__ = ["PlannedFlight", "plan_flights", "scenario_document", "source_hash"]

SOURCE_PACKAGES = (
    "quadcosim",
    "quadcosim.fmu",
    "quadcosim.controller",
    "quadcosim.timing",
    "quadcosim.link",
    "quadcosim.scenarios",
)
"""The packages whose source files source_hash() covers: each one's folder, recursively, but
for the folders of the others (an install nests them in quadcosim/, a checkout keeps them
beside it: the same sources give the same hash either way)."""
SOURCE_SUFFIXES = (".py", ".toml", ".c", ".h", ".xml")
"""Python and TOML sources, and the FMU's C sources and model description (the plant)."""


@dataclass(frozen=True, kw_only=True)
class PlannedFlight(FlightSpec):
    """One flight of a campaign, fully resolved: a FlightSpec (key, scenario, controller, link)
    with what its row names it by.

    key: hex SHA-256 (module doc); scenario_name: as the spec names it; factors: every factor's
    value as flown, by key (relative ones multiplied out, grid levels included); scenario: with
    duration, seed and factors applied; link: the in-process link (no impairment unless link.*
    factors say otherwise), seeded with the sample's seed.
    """

    scenario_name: str
    sample: int
    seed: int
    factors: dict[str, float]


def plan_flights(spec: CampaignSpec, samples: list[Sample]) -> list[PlannedFlight]:
    """The flights of `samples` (draw_samples) in every scenario, grid cell and controller.

    InputError naming the file, the key, the sample and the value when a drawn value (a normal's
    tail, a relative product) falls outside the key's range or makes an invalid scenario.
    """
    flights = []
    for name in spec.scenarios:
        try:
            base = spec.load_scenario(name)
        except InputError as exc:
            raise CampaignError(f"{spec.source}: campaign.scenarios: {exc}") from None
        scenario_digest = _digest(
            None,
            {
                "version": __version__,
                "source_hash": source_hash(),
                "scenario_name": name,
                "scenario": scenario_document(base),
                "plant_fmu_sha256": _file_sha256(base.plant_fmu),
            },
        )
        for cell in grid_cells(spec):
            for sample in samples:
                values = _flown_values(spec, name, base, cell, sample)
                scenario = _resolved(spec, name, base.with_seed(sample.seed), values, sample)
                link = link_from_values(values, sample.seed)
                sample_digest = _digest(
                    scenario_digest,
                    {
                        "sample": sample.index,
                        "seed": sample.seed,
                        "factors": values,
                        "link": dataclasses.asdict(link),
                    },
                )
                for controller in spec.controllers:
                    flights.append(
                        PlannedFlight(
                            key=_digest(sample_digest, {"controller": controller}).hexdigest(),
                            scenario_name=name,
                            controller=controller,
                            sample=sample.index,
                            seed=sample.seed,
                            factors=dict(values),
                            scenario=scenario,
                            link=link,
                            transport=transport_for(controller),
                        )
                    )
    return flights


def _flown_values(
    spec: CampaignSpec, name: str, base: Scenario, cell: dict[str, float], sample: Sample
) -> dict[str, float]:
    values = {}
    for factor in spec.factors:
        drawn = cell[factor.key] if factor.is_grid else sample.values[factor.key]
        try:
            own = own_value(base, factor.key) if factor.relative else 1.0
        except ValueError as exc:
            raise CampaignError(
                f'{spec.source}: factors."{factor.key}" on scenario {name!r}: {exc}'
            ) from None
        flown = own * drawn if factor.relative else drawn
        rule = factor.target.limit.violation(flown)
        if rule is not None:
            how = f" (relative to its {own:g}: {flown:g})" if factor.relative else ""
            raise CampaignError(
                f'{spec.source}: factors."{factor.key}" sample {sample.index} on scenario '
                f"{name!r} drew {drawn:g}{how}: {rule}"
            )
        values[factor.key] = float(flown)
    return values


def _resolved(
    spec: CampaignSpec, name: str, scenario: Scenario, values: dict[str, float], sample: Sample
) -> Scenario:
    try:
        return apply_factor_values(scenario, values)
    except ValueError as exc:
        flown = ", ".join(f"{k} = {v:g}" for k, v in values.items())
        raise CampaignError(
            f"{spec.source}: factors sample {sample.index} on scenario {name!r} ({flown}): {exc}"
        ) from None


def _digest(parent: Any, part: dict[str, Any]) -> Any:
    """`parent` (a SHA-256 object, None: a new one) continued with part's canonical JSON line."""
    digest = hashlib.sha256() if parent is None else parent.copy()
    text = json.dumps(canonical(part), sort_keys=True, separators=(",", ":"), allow_nan=False)
    digest.update(text.encode("utf-8") + b"\n")
    return digest


def _file_sha256(path: Path | None) -> str | None:
    """The content hash of a foreign plant FMU (its path alone would not notice a rebuild)."""
    return None if path is None else hashlib.sha256(Path(path).read_bytes()).hexdigest()


def scenario_document(scenario: Scenario) -> dict[str, Any]:
    """The scenario as canonical plain data: every field but `source` (where it was read from
    does not change the flight)."""
    document = canonical(scenario)
    document.pop("source", None)
    return document


def canonical(value: Any) -> Any:
    """Plain JSON data of value: dataclasses (their init fields, with their type's name),
    tuples, numpy arrays and scalars; floats stay exact (json writes their shortest repr)."""
    if value is None or isinstance(value, str | bool | int | float):
        return value
    if isinstance(value, list | tuple):
        return [canonical(v) for v in value]
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in value.items()}
    if isinstance(value, np.ndarray | np.generic):
        return canonical(value.tolist())
    if not dataclasses.is_dataclass(value):
        raise TypeError(f"no canonical form for {type(value).__name__}: {value!r}")
    out: dict[str, Any] = {"__type__": type(value).__name__}
    for f in dataclasses.fields(value):
        if f.init:
            out[f.name] = canonical(getattr(value, f.name))
    return out


@functools.cache
def source_hash() -> str:
    """SHA-256 over the package's source files (SOURCE_SUFFIXES, sorted by their path inside
    the package), computed once per process."""
    files: dict[str, Path] = {}
    folders = {package: Path(import_module(package).__file__).parent for package in SOURCE_PACKAGES}
    for package, folder in folders.items():
        prefix = package.removeprefix("quadcosim").lstrip(".").replace(".", "/")
        others = [other for other in folders.values() if folder in other.parents]
        for path in folder.rglob("*"):
            if (
                path.suffix in SOURCE_SUFFIXES
                and "__pycache__" not in path.parts
                and path.is_file()
                and not any(other in path.parents for other in others)
            ):
                relative = path.relative_to(folder).as_posix()
                files[f"{prefix}/{relative}" if prefix else relative] = path
    digest = hashlib.sha256()
    for name in sorted(files):
        content = files[name].read_bytes()
        digest.update(f"{name}\0{len(content)}\0".encode())
        digest.update(content)
    return digest.hexdigest()
