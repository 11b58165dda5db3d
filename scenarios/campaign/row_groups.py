"""Groups of a flights table's rows: one scenario × controller (× one level of every grid factor).

The table comes as numpy columns by name (columns_of). A group's key is (scenario, controller,
levels), levels the tuple of its grid factors' values (the "values" factors, dotted keys) in the
Grouping's order. Groups are listed in report order: scenario and controller in the campaign's
order (campaign.json first, then as they appear), within a scenario by levels, then controller.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

Levels = tuple[float, ...]
GroupKey = tuple[str, str, Levels]


def columns_of(table: Any) -> dict[str, np.ndarray]:
    """A pyarrow Table (or a mapping of column name -> array-like) as numpy arrays by name:
    strings as object arrays, numbers as they are (nulls of a number column as NaN)."""
    if isinstance(table, Mapping):
        return {name: np.asarray(values) for name, values in table.items()}
    return {name: np.asarray(table.column(name).to_numpy()) for name in table.column_names}


def ordered(found: Sequence[str], preferred: Sequence[str] = ()) -> list[str]:
    """The distinct values of `found`: those in `preferred` in its order, then the rest in
    order of first appearance."""
    present = dict.fromkeys(str(value) for value in found)
    return [name for name in preferred if name in present] + [
        name for name in present if name not in preferred
    ]


def group_rows(
    columns: Mapping[str, np.ndarray], grid_factors: Sequence[str]
) -> dict[GroupKey, np.ndarray]:
    """Row indices of every (scenario, controller, levels) group, levels a tuple of the grid
    factors' values (in grid_factors' order), groups in order of first appearance."""
    scenario, controller = columns["scenario"], columns["controller"]
    level_columns = [np.asarray(columns[name], dtype=float) for name in grid_factors]
    groups: dict[GroupKey, list[int]] = {}
    for row in range(len(scenario)):
        levels = tuple(float(column[row]) for column in level_columns)
        groups.setdefault((str(scenario[row]), str(controller[row]), levels), []).append(row)
    return {key: np.asarray(rows, dtype=int) for key, rows in groups.items()}


def rows_of(columns: Mapping[str, np.ndarray], scenario: str, controller: str) -> np.ndarray:
    """Boolean mask of the rows one controller flew in one scenario (every grid level)."""
    return (columns["scenario"] == scenario) & (columns["controller"] == controller)


@dataclass(frozen=True)
class Grouping:
    """What splits a table into groups, in report order: its scenarios, its controllers and
    the dotted keys of the grid factors whose levels split them further."""

    scenarios: tuple[str, ...]
    controllers: tuple[str, ...]
    grid_factors: tuple[str, ...] = ()

    @classmethod
    def of_campaign(
        cls, columns: Mapping[str, np.ndarray], campaign: Mapping[str, Any]
    ) -> Grouping:
        """The scenarios and controllers the table holds (campaign.json's order first) and the
        campaign's grid factors (kind "values") that it holds; campaign is campaign.json."""
        spec = campaign.get("campaign") or {}
        factors = spec.get("factors") or []
        return cls(
            tuple(ordered(columns["scenario"], spec.get("scenarios") or ())),
            tuple(ordered(columns["controller"], spec.get("controllers") or ())),
            tuple(f["key"] for f in factors if f.get("kind") == "values" and f["key"] in columns),
        )

    def groups(self, columns: Mapping[str, np.ndarray]) -> dict[GroupKey, np.ndarray]:
        """group_rows() of the table in report order: scenario, then levels, then controller."""
        groups = group_rows(columns, self.grid_factors)
        scenario_rank = {name: i for i, name in enumerate(self.scenarios)}
        controller_rank = {name: i for i, name in enumerate(self.controllers)}
        order = sorted(groups, key=lambda k: (scenario_rank[k[0]], k[2], controller_rank[k[1]]))
        return {key: groups[key] for key in order}

    def levels(self, levels: Levels) -> dict[str, float]:
        """A group key's levels by grid factor name ({} without grid factors)."""
        return dict(zip(self.grid_factors, levels, strict=True))

    def head(self, key: GroupKey) -> dict[str, Any]:
        """The fields that name a group in stats.json: scenario, controller, levels."""
        return {"scenario": key[0], "controller": key[1], "levels": self.levels(key[2])}

    def names(self) -> dict[str, list[str]]:
        """stats.json's "scenarios", "controllers" and "grid_factors"."""
        return {
            "scenarios": list(self.scenarios),
            "controllers": list(self.controllers),
            "grid_factors": list(self.grid_factors),
        }
