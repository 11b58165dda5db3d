"""Groups of a flights table's rows and their report order (scenarios/campaign/row_groups.py)."""

from __future__ import annotations

import numpy as np

from quadcosim.scenarios.campaign.row_groups import Grouping, columns_of, ordered, rows_of

DELAY = {"key": "link.delay_steps", "kind": "values", "params": [0, 2], "relative": False}
MASS = {"key": "plant.mass_scale", "kind": "uniform", "params": [0.9, 1.1], "relative": True}


def _columns() -> dict[str, np.ndarray]:
    """Rows as a pool writes them: out of order, a controller the campaign does not name."""
    rows = [
        ("hover", "b", 2.0),
        ("figure8", "extra", 0.0),
        ("figure8", "b", 2.0),
        ("hover", "a", 0.0),
        ("figure8", "a", 2.0),
        ("figure8", "a", 0.0),
        ("figure8", "b", 0.0),
    ]
    scenario, controller, delay = zip(*rows, strict=True)
    return columns_of(
        {
            "scenario": np.array(scenario, dtype=object),
            "controller": np.array(controller, dtype=object),
            "link.delay_steps": delay,
            "plant.mass_scale": np.linspace(0.9, 1.1, len(rows)),
        }
    )


def test_ordered_puts_the_preferred_names_first():
    assert ordered(["c", "a", "c", "b"], ["b", "a", "z"]) == ["b", "a", "c"]


def test_the_grouping_follows_the_campaign_and_keeps_only_grid_factors():
    campaign = {"campaign": {"scenarios": ["hover", "figure8"], "controllers": ["b", "a"],
                             "factors": [MASS, DELAY]}}  # fmt: skip
    grouping = Grouping.of_campaign(_columns(), campaign)
    assert grouping == Grouping(("hover", "figure8"), ("b", "a", "extra"), ("link.delay_steps",))
    assert grouping.names()["grid_factors"] == ["link.delay_steps"]


def test_groups_are_in_report_order_scenario_levels_controller():
    grouping = Grouping(("figure8", "hover"), ("a", "b", "extra"), ("link.delay_steps",))
    groups = grouping.groups(_columns())
    assert list(groups) == [
        ("figure8", "a", (0.0,)),
        ("figure8", "b", (0.0,)),
        ("figure8", "extra", (0.0,)),
        ("figure8", "a", (2.0,)),
        ("figure8", "b", (2.0,)),
        ("hover", "a", (0.0,)),
        ("hover", "b", (2.0,)),
    ]
    assert groups[("figure8", "a", (2.0,))].tolist() == [4]
    assert grouping.head(("hover", "b", (2.0,))) == {
        "scenario": "hover",
        "controller": "b",
        "levels": {"link.delay_steps": 2.0},
    }


def test_rows_of_one_controller_in_one_scenario_span_every_level():
    assert np.flatnonzero(rows_of(_columns(), "figure8", "a")).tolist() == [4, 5]
