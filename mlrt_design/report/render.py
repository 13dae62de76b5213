"""Render a report `Document` to self-contained HTML and to Markdown with Jinja2 templates.

Both formats come from the same view-models: `templates/report.html.j2` (autoescaped) and
`templates/report.md.j2` lay out the sections, tables and figures; `templates/prose/*.txt.j2`
word the paragraphs from the values a section selected. Rendering formats those values and
nothing else: it runs no design, analysis or simulation.
"""

from __future__ import annotations

import base64
import re

import jinja2
from markupsafe import Markup, escape

from mlrt_design.report.document import Document, Figure, Paragraph, Preformatted, Prose, Table

__all__ = ["FIGURE_DIR", "prose_text", "to_html", "to_markdown"]

FIGURE_DIR = "figures"

_ENV = jinja2.Environment(
    loader=jinja2.PackageLoader("mlrt_design.report", "templates"),
    autoescape=jinja2.select_autoescape(enabled_extensions=("html.j2",), default=False),
    undefined=jinja2.StrictUndefined,
    trim_blocks=True,
    lstrip_blocks=True,
    keep_trailing_newline=True,
)


def prose_text(block: Paragraph | Prose | str) -> str:
    """The text of a paragraph or caption: a Prose block's template rendered with its context,
    line breaks of the template folded into spaces (inline markup `**…**`, `` `…` `` kept)."""
    if isinstance(block, str):
        return block
    if isinstance(block, Paragraph):
        return block.text
    text = _ENV.get_template(f"prose/{block.template}.txt.j2").render(**block.context)
    return re.sub(r"\s+", " ", text).strip()


def _inline_html(text: str) -> Markup:
    """Escaped text with `**bold**` and `` `code` `` turned into tags."""
    out = str(escape(text))
    out = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", out)
    return Markup(re.sub(r"`(.+?)`", r"<code>\1</code>", out))


def _md_cell(text) -> str:
    return str(text).replace("|", "\\|")


def _md_align(numeric: list[bool]) -> str:
    """The Markdown alignment row: numbers right, text left."""
    return "|" + "|".join("---:" if num else ":---" for num in numeric) + "|"


def _md_row(row, status: bool | None) -> str:
    """A table row's cells joined by " | ", the first marked ✅/❌ when the row has a status."""
    mark = "" if status is None else ("✅ " if status else "❌ ")
    return mark + " | ".join(_md_cell(c) for c in row)


def _b64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii")


_ENV.filters.update(
    inline=_inline_html, md_cell=_md_cell, md_align=_md_align, md_row=_md_row, b64=_b64, prose=prose_text
)
_ENV.tests.update(
    paragraph=lambda b: isinstance(b, (Paragraph, Prose)),
    table=lambda b: isinstance(b, Table),
    figure=lambda b: isinstance(b, Figure),
    preformatted=lambda b: isinstance(b, Preformatted),
)


def _context(doc: Document) -> dict:
    return {"doc": doc, "figure_dir": FIGURE_DIR}


def to_html(doc: Document) -> str:
    """A single self-contained HTML page (figures embedded as base64 PNG, no external resources)."""
    return _ENV.get_template("report.html.j2").render(**_context(doc))


def to_markdown(doc: Document) -> str:
    """Markdown with figures referenced as `figures/<name>.png` beside the file."""
    text = _ENV.get_template("report.md.j2").render(**_context(doc))
    return re.sub(r"\n{3,}", "\n\n", text).rstrip("\n") + "\n"
