"""A small document model for the stability report, rendered to HTML and Markdown.

Sections hold blocks (paragraphs, tables, figures, check summaries); the renderers in
`render.py` turn the same document into a self-contained HTML page (figures embedded
as base64 PNG) and a Markdown file with PNG figures beside it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Paragraph:
    """Plain text; `**bold**` and `` `code` `` are the only inline markup."""

    text: str


@dataclass(frozen=True)
class Table:
    """A table of already-formatted cells; `status` marks rows pass/fail for colouring."""

    headers: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str = ""
    status: tuple[bool | None, ...] = ()


@dataclass(frozen=True)
class Figure:
    """A PNG figure: `png` bytes, a file stem `name`, and a caption."""

    name: str
    png: bytes
    caption: str


@dataclass(frozen=True)
class Preformatted:
    """Text shown verbatim (a configuration file, a version list).

    With a `summary` the HTML shows it folded (a click unfolds it); Markdown shows it whole.
    """

    text: str
    summary: str = ""


Block = Paragraph | Table | Figure | Preformatted


@dataclass
class Section:
    """A titled section with its blocks and optional subsections."""

    title: str
    anchor: str
    blocks: list[Block] = field(default_factory=list)
    subsections: list[Section] = field(default_factory=list)

    def add(self, *blocks: Block) -> Section:
        self.blocks.extend(blocks)
        return self


@dataclass
class Document:
    """The whole report: a title, a pass/fail verdict, sections, and free metadata."""

    title: str
    passed: bool
    sections: list[Section] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)

    def figures(self) -> list[Figure]:
        """Every figure of the document, in reading order."""

        def walk(section: Section):
            for block in section.blocks:
                if isinstance(block, Figure):
                    yield block
            for sub in section.subsections:
                yield from walk(sub)

        return [fig for section in self.sections for fig in walk(section)]
