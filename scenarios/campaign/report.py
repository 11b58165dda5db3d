"""The campaign report: DIR/report.md and a self-contained DIR/report.html from the results.

Reads DIR/flights.parquet and DIR/campaign.json (checked: campaign_folder.py) and computes
the statistics (stats_document.py, also written as DIR/stats.json), never reading a stats.json
back; flies nothing. The report is a list of blocks rendered twice (report_document.py): as
Markdown, whose figures are PNG files in DIR/report_figures/, and as HTML with the same figures
embedded, so report.html opens from disk with no other file and no network.

Sections: what was flown (spec, factors, flights by status, every flight that did not
complete with its message); the paired tests in words; a box plot of each main metric per
controller and scenario; each factor against the metrics with 95 % CI bands; the Sobol indices
when the campaign is sobol; per-group summary tables (report_text_sections.py,
report_figure_sections.py).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from quadcosim.scenarios.campaign.campaign_folder import read_campaign, read_flights
from quadcosim.scenarios.campaign.report_document import (
    FIGURES_DIR,
    Block,
    Figure,
    Heading,
    to_html,
    to_markdown,
)
from quadcosim.scenarios.campaign.report_figure_sections import (
    distribution_section,
    factor_section,
)
from quadcosim.scenarios.campaign.report_text_sections import (
    flown_section,
    paired_section,
    sobol_section,
    summary_section,
)
from quadcosim.scenarios.campaign.row_groups import columns_of
from quadcosim.scenarios.campaign.stats_document import campaign_stats, write_stats
from quadcosim.scenarios.output.outputs import write_atomically

REPORT_MD = "report.md"
REPORT_HTML = "report.html"


def report_blocks(
    columns: Mapping[str, np.ndarray], campaign: Mapping[str, Any], stats: Mapping[str, Any]
) -> list[Block]:
    """The whole report as blocks (module docstring), from the table's columns, campaign.json
    and stats.json."""
    spec = campaign.get("campaign") or {}
    title = "Campaign report" + (f": {spec['description']}" if spec.get("description") else "")
    blocks: list[Block] = [Heading(1, title)]
    blocks += flown_section(campaign, columns, stats)
    if stats["flights"]["total"] == 0:
        return blocks
    blocks += paired_section(stats)
    blocks += distribution_section(columns, stats)
    blocks += factor_section(columns, campaign, stats)
    blocks += sobol_section(stats)
    blocks += summary_section(stats)
    return blocks


def write_report(directory: Path, stats: Mapping[str, Any] | None = None) -> tuple[Path, Path]:
    """Render DIR/report.md (figures in DIR/report_figures/) and the self-contained
    DIR/report.html from the campaign folder's results, without flying; returns both paths.
    stats: the folder's stats.json document (None: computed and written now)."""
    directory = Path(directory)
    campaign = read_campaign(directory)
    columns = columns_of(read_flights(directory, campaign))
    if stats is None:
        stats = campaign_stats(columns, campaign)
        write_stats(directory, stats)
    blocks = report_blocks(columns, campaign, stats)
    figures = directory / FIGURES_DIR
    for figure in (b for b in blocks if isinstance(b, Figure)):
        figures.mkdir(exist_ok=True)
        write_atomically(
            figures / f"{figure.name}.png", lambda tmp, f=figure: tmp.write_bytes(f.png)
        )
    markdown = write_atomically(
        directory / REPORT_MD, lambda tmp: tmp.write_text(to_markdown(blocks), "utf-8")
    )
    page = write_atomically(
        directory / REPORT_HTML, lambda tmp: tmp.write_text(to_html(blocks), "utf-8")
    )
    return markdown, page
