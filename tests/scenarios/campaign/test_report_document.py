"""The report's blocks as Markdown and HTML (scenarios/campaign/report_document.py)."""

from __future__ import annotations

from quadcosim.scenarios.campaign.report_document import (
    Bullets,
    Figure,
    Heading,
    Paragraph,
    Table,
    markdown_table,
    to_html,
    to_markdown,
)

BLOCKS = [
    Heading(1, "Campaign report: a < b"),
    Paragraph("x & y"),
    Bullets(["one", "two"]),
    Table(["a|b", "c"], [["1", "line\nbreak"]]),
    Figure("box_rmse_m", b"\x89PNG", "rmse_m [mm]"),
]


def test_markdown_escapes_table_cells_and_links_the_figure_file():
    assert markdown_table(["a|b", "c"], [["1", "line\nbreak"]]) == (
        "| a\\|b | c |\n|---|---|\n| 1 | line break |"
    )
    assert to_markdown(BLOCKS) == (
        "# Campaign report: a < b\n\nx & y\n\n- one\n- two\n\n"
        "| a\\|b | c |\n|---|---|\n| 1 | line break |\n\n"
        "![rmse_m [mm]](report_figures/box_rmse_m.png)\n\n*rmse_m [mm]*\n"
    )


def test_html_escapes_text_and_embeds_the_figure():
    page = to_html(BLOCKS)
    assert "<title>Campaign report: a &lt; b</title>" in page
    assert "<p>x &amp; y</p>" in page and "<ul><li>one</li><li>two</li></ul>" in page
    assert '<img alt="rmse_m [mm]" src="data:image/png;base64,iVBORw==">' in page
    assert page.startswith("<!DOCTYPE html>") and page.endswith("</html>\n")
