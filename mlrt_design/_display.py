"""How result objects show themselves in a notebook: a small HTML table, pandas frames, the units.

One helper for every result class (design results here, simulation results after them),
so each table looks the same: a caption, a header row, numbers to four significant digits,
units in their own column, booleans as yes/no and a missing value as "—"; tracking errors in
µm and mrad (`DISPLAY_UNITS`) in tables and figures alike. Nothing here
imports the rest of the package, so any layer can use it without an import cycle.
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = [
    "DISPLAY_UNITS",
    "format_value",
    "html_table",
    "key_numbers_html",
    "require_pandas",
    "records_frame",
]

#: SI unit → (display unit, factor) of the publication's tables: tracking errors in µm and mrad
#: (shared by the result objects, the report and the figures)
DISPLAY_UNITS: dict[str, tuple[str, float]] = {"m": ("µm", 1e6), "rad": ("mrad", 1e3)}


def format_value(value: Any, digits: int = 4) -> str:
    """Text of one table cell: floats to `digits` significant digits, bools yes/no, None "—"."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float) or hasattr(value, "dtype"):
        x = float(value)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "∞" if x > 0 else "−∞"
        return f"{x:.{digits}g}"
    if isinstance(value, str):
        return value
    if isinstance(value, Iterable):
        return "[" + ", ".join(format_value(v, digits) for v in value) + "]"
    return str(value)


def html_table(
    header: Sequence[str],
    rows: Iterable[Sequence[Any]],
    *,
    caption: str | None = None,
    notes: Sequence[str] = (),
) -> str:
    """An HTML ``<table>`` (every cell escaped) with an optional caption and notes below it."""
    parts = ['<table class="mlrt-design">']
    if caption:
        parts.append(f"<caption>{html.escape(caption)}</caption>")
    parts.append("<thead><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr></thead>")
    parts.append("<tbody>")
    for row in rows:
        cells = "".join(f"<td>{html.escape(format_value(v))}</td>" for v in row)
        parts.append(f"<tr>{cells}</tr>")
    parts.append("</tbody></table>")
    parts.extend(f"<p>{html.escape(n)}</p>" for n in notes)
    return "".join(parts)


def key_numbers_html(caption: str, rows: Iterable[tuple[str, Any, str]], *, notes: Sequence[str] = ()) -> str:
    """The table of a result's key numbers: one (quantity, value, unit) per row."""
    return html_table(("quantity", "value", "unit"), rows, caption=caption, notes=notes)


def require_pandas():
    """The pandas module, imported on first use (it costs ~0.3 s of import), or an ImportError saying how to get it."""
    try:
        import pandas as pd
    except ImportError as exc:
        raise ImportError(
            "to_pandas() needs pandas (a dependency of mlrt-design that is missing here): pip install pandas"
        ) from exc
    return pd


def records_frame(records: Sequence[Mapping[str, Any]], *, index: str | None = None):
    """A pandas DataFrame of `records` (one dict per row), indexed by column `index` if given."""
    pd = require_pandas()
    frame = pd.DataFrame.from_records(list(records))
    return frame.set_index(index) if index is not None else frame
