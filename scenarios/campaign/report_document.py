"""The campaign report as blocks, and its two renderings: Markdown and one self-contained HTML page.

A report is a list of blocks (headings, paragraphs, bullet lists, tables, figures). In Markdown
a figure links its PNG file in DIR/report_figures/; in HTML the same PNG is embedded as a data:
URI, with inline CSS, no script and no external resource, so the page opens from disk alone.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass

FIGURES_DIR = "report_figures"


@dataclass(frozen=True)
class Heading:
    level: int
    text: str


@dataclass(frozen=True)
class Paragraph:
    text: str


@dataclass(frozen=True)
class Bullets:
    items: Sequence[str]


@dataclass(frozen=True)
class Table:
    header: Sequence[str]
    rows: Sequence[Sequence[str]]


@dataclass(frozen=True)
class Figure:
    name: str
    """File stem in DIR/report_figures/."""
    png: bytes
    caption: str


Block = Heading | Paragraph | Bullets | Table | Figure


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table (no trailing newline); a "|" in a cell is escaped, a newline a space."""
    lines = ["| " + " | ".join(map(_md_cell, header)) + " |"]
    lines.append("|" + "---|" * len(header))
    lines += ["| " + " | ".join(map(_md_cell, row)) + " |" for row in rows]
    return "\n".join(lines)


def _markdown_block(block: Block) -> str:
    if isinstance(block, Heading):
        return f"{'#' * block.level} {block.text}"
    if isinstance(block, Paragraph):
        return block.text
    if isinstance(block, Bullets):
        return "\n".join(f"- {item}" for item in block.items)
    if isinstance(block, Table):
        return markdown_table(block.header, block.rows)
    return f"![{block.caption}]({FIGURES_DIR}/{block.name}.png)\n\n*{block.caption}*"


def to_markdown(blocks: Sequence[Block]) -> str:
    """The blocks as Markdown; a figure links DIR/report_figures/<name>.png."""
    return "\n\n".join(map(_markdown_block, blocks)) + "\n"


HTML_STYLE = """
body { font-family: sans-serif; margin: 0 auto; padding: 1em 2em; max-width: 1150px;
       color: #222; background: #fff; line-height: 1.4; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.6em; text-align: left; }
th { background: #eee; }
figure { margin: 1em 0; }
img { max-width: 100%; height: auto; }
figcaption { font-style: italic; color: #444; }
"""


def _html_block(block: Block) -> str:
    if isinstance(block, Heading):
        return f"<h{block.level}>{html.escape(block.text)}</h{block.level}>"
    if isinstance(block, Paragraph):
        return f"<p>{html.escape(block.text)}</p>"
    if isinstance(block, Bullets):
        items = "".join(f"<li>{html.escape(item)}</li>" for item in block.items)
        return f"<ul>{items}</ul>"
    if isinstance(block, Table):
        head = "".join(f"<th>{html.escape(cell)}</th>" for cell in block.header)
        body = "".join(
            "<tr>" + "".join(f"<td>{html.escape(cell)}</td>" for cell in row) + "</tr>"
            for row in block.rows
        )
        return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
    data = base64.b64encode(block.png).decode("ascii")
    caption = html.escape(block.caption)
    return (
        f'<figure><img alt="{caption}" src="data:image/png;base64,{data}">'
        f"<figcaption>{caption}</figcaption></figure>"
    )


def to_html(blocks: Sequence[Block]) -> str:
    """The blocks as one HTML page: figures embedded as data:image/png URIs, inline CSS, no
    script and no external resource."""
    title = next((b.text for b in blocks if isinstance(b, Heading)), "Campaign report")
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{HTML_STYLE}</style>\n</head>\n<body>\n"
        + "\n".join(map(_html_block, blocks))
        + "\n</body>\n</html>\n"
    )
