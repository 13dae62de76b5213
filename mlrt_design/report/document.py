"""The stability report's view-models: typed cells, checks, blocks, sections, the document.

Sections (`mlrt_design.report.sections_*`) build these from the collected result objects; the
renderer (`render.py`, Jinja2 templates) turns the same document into self-contained HTML and
into Markdown. A number stays a number until it is rendered: a `Quantity` carries its value,
unit and digits and formats itself, so the renderer aligns a column by the type of its cells
(numbers right, text left), never by the look of a string.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

__all__ = [
    "Quantity",
    "Text",
    "Values",
    "Flagged",
    "Limit",
    "Cell",
    "CheckView",
    "Paragraph",
    "Prose",
    "Table",
    "Figure",
    "Preformatted",
    "Block",
    "Section",
    "Document",
    "number_text",
]

Sense = Literal["<", "<=", ">", ">=", "in"]
_SENSE_TEXT = {"<": "< ", "<=": "≤ ", ">": "> ", ">=": "≥ "}


def number_text(value: float | int | bool | None, digits: int = 4, *, fixed: bool = False) -> str:
    """`value` as text: `digits` significant digits (or decimals when `fixed`), − for minus,
    ∞ for infinity, — for missing (None or NaN), yes/no for a bool."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value).replace("-", "−")
    x = float(value)
    if math.isnan(x):
        return "—"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    text = f"{x:.{digits}f}" if fixed else f"{x:.{digits}g}"
    return text.replace("-", "−")


@dataclass(frozen=True)
class Quantity:
    """A number with its display unit: `value` (None: missing) [unit], `digits` significant
    digits, or decimals when `fixed` (the publication's tables give 3 decimals)."""

    value: float | int | None
    unit: str = ""
    digits: int = 4
    fixed: bool = False

    numeric = True

    @property
    def number(self) -> str:
        """The number alone."""
        return number_text(self.value, self.digits, fixed=self.fixed)

    def __str__(self) -> str:
        text = self.number
        if not self.unit or text == "—":
            return text
        # degrees of angle attach to the number (68.5°); every other unit, % included, is spaced
        return f"{text}{self.unit}" if self.unit == "°" else f"{text} {self.unit}"


@dataclass(frozen=True)
class Text:
    """A cell of words (a name, a description, a remark)."""

    text: str

    numeric = False

    def __str__(self) -> str:
        return self.text


@dataclass(frozen=True)
class Values:
    """Several numbers in one cell, e.g. singular values, or "0.95 at 3.1 Hz" (sep " at ")."""

    items: tuple[Quantity, ...]
    sep: str = ", "
    brackets: bool = False

    numeric = True

    def __str__(self) -> str:
        inner = self.sep.join(str(q) for q in self.items)
        return f"[{inner}]" if self.brackets else inner


@dataclass(frozen=True)
class Flagged:
    """A cell marked as failing (✗) when `passed` is False."""

    cell: Quantity | Values
    passed: bool

    numeric = True

    def __str__(self) -> str:
        return str(self.cell) if self.passed else f"✗ {self.cell}"


@dataclass(frozen=True)
class Limit:
    """A check's bound with its sense: "≥ 45", "< 1", or "67.5 – 69.5" (sense "in")."""

    sense: Sense
    bound: Quantity | tuple[Quantity, Quantity]

    numeric = True

    def __str__(self) -> str:
        if self.sense == "in":
            low, high = self.bound
            return f"{low} – {high}"
        return _SENSE_TEXT[self.sense] + str(self.bound)


Cell = Quantity | Text | Values | Flagged | Limit


@dataclass(frozen=True)
class CheckView:
    """One design check as the report shows it: its value against its limit, in its sense."""

    name: str
    value: Quantity
    limit: Limit
    passed: bool
    description: str


@dataclass(frozen=True)
class Paragraph:
    """Literal text (messages that other layers wrote); `**bold**` and `` `code` `` markup."""

    text: str


@dataclass(frozen=True)
class Prose:
    """A paragraph written by template `template` (under templates/prose/) from `context`.

    The context holds view-model values (`Quantity` and friends render themselves); the
    template only selects and words them, so every fact in the text comes from the data.
    """

    template: str
    context: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Table:
    """A table of typed cells; `status` marks rows pass/fail (None: unmarked) for colouring."""

    headers: tuple[str, ...]
    rows: tuple[tuple[Cell, ...], ...]
    caption: str | Prose = ""
    status: tuple[bool | None, ...] = ()

    def numeric_columns(self) -> list[bool]:
        """Per column: True when every cell present is a number type (the first column never)."""
        return [
            i > 0 and all(row[i].numeric for row in self.rows if i < len(row))
            for i in range(len(self.headers))
        ]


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


Block = Paragraph | Prose | Table | Figure | Preformatted


@dataclass
class Section:
    """A titled section with its blocks and optional subsections."""

    title: str
    anchor: str
    blocks: list[Block] = field(default_factory=list)
    subsections: list[Section] = field(default_factory=list)

    def add(self, *blocks: Block | None) -> Section:
        """Append the blocks that are not None; returns the section."""
        self.blocks.extend(b for b in blocks if b is not None)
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
