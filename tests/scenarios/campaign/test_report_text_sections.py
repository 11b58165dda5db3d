"""The report's sections of words and tables (scenarios/campaign/report_text_sections.py)."""

from __future__ import annotations

from quadcosim.scenarios.campaign.report_document import Bullets, Table, to_markdown
from quadcosim.scenarios.campaign.report_text_sections import MAX_LISTED, sobol_section


def test_the_sobol_indices_are_a_table():
    sobol = {
        "names": ["plant.mass_scale", "seed"],
        "reason": None,
        "indices": [
            {
                "scenario": "figure8",
                "controller": "mpc",
                "levels": {},
                "metric": "rmse_m",
                "n": 64,
                "S1": {"plant.mass_scale": 0.91, "seed": -0.01},
                "S1_conf": {"plant.mass_scale": 0.05, "seed": 0.02},
                "ST": {"plant.mass_scale": 0.97, "seed": 0.08},
                "ST_conf": {"plant.mass_scale": 0.04, "seed": 0.01},
            }
        ],
        "skipped": [
            {
                "scenario": "figure8",
                "controller": "pid",
                "levels": {},
                "metric": "rmse_m",
                "reason": "2 of 64 flights have no finite value",
            }
        ],
    }
    blocks = sobol_section({"sobol": sobol, "grid_factors": []})
    (table,) = [b for b in blocks if isinstance(b, Table)]
    assert table.header == [
        "scenario",
        "controller",
        "plant.mass_scale S1",
        "plant.mass_scale ST",
        "seed S1",
        "seed ST",
    ]
    assert table.rows == [
        ["figure8", "mpc", "0.91 ± 0.05", "0.97 ± 0.04", "\N{MINUS SIGN}0.01 ± 0.02", "0.08 ± 0.01"]
    ]
    text = to_markdown(blocks)
    assert "figure8 / pid rmse_m: 2 of 64 flights have no finite value" in text
    assert sobol_section({"grid_factors": []}) == []


def test_a_long_list_shows_the_first_fifty_and_counts_the_rest():
    skipped = [
        {"scenario": "s", "controller": f"c{i}", "levels": {}, "metric": "rmse_m", "reason": "x"}
        for i in range(MAX_LISTED + 10)
    ]
    sobol = {"names": [], "reason": None, "indices": [], "skipped": skipped}
    (bullets,) = [b for b in sobol_section({"sobol": sobol}) if isinstance(b, Bullets)]
    assert len(bullets.items) == MAX_LISTED + 1
    assert bullets.items[-2] == f"s / c{MAX_LISTED - 1} rmse_m: x"
    assert bullets.items[-1] == "… and 10 more (see stats.json)"
