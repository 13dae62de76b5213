"""Render a report `Document` to self-contained HTML and to Markdown."""

from __future__ import annotations

import base64
import html
import re

from mlrt_design.report.document import Document, Figure, Paragraph, Preformatted, Section, Table

FIGURE_DIR = "figures"

_CSS = """
body{font-family:-apple-system,'Segoe UI',Roboto,Helvetica,Arial,sans-serif;max-width:1100px;
margin:2em auto;padding:0 1.2em;color:#1d2329;line-height:1.45}
h1{font-size:1.7em;margin-bottom:.2em}h2{border-bottom:2px solid #d5dbe1;padding-bottom:.2em;margin-top:1.8em}
h3{margin-top:1.4em}table{border-collapse:collapse;margin:.6em 0 1em;font-size:.92em}
th,td{border:1px solid #cfd6dd;padding:.3em .6em;text-align:left;vertical-align:top}th{background:#eef2f5}
td.num,th.num{text-align:right}caption{caption-side:bottom;font-size:.85em;color:#555;
text-align:left;padding-top:.3em}tr.pass td:first-child{border-left:5px solid #2e8b57}
tr.fail td{background:#fde8e8}tr.fail td:first-child{border-left:5px solid #c0392b}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #e1e6ea}
figcaption{font-size:.88em;color:#444}pre{background:#f6f8fa;padding:.8em;overflow-x:auto;font-size:.82em}
.verdict{display:inline-block;padding:.35em .9em;border-radius:4px;font-weight:600;color:#fff}
.verdict.pass{background:#2e8b57}.verdict.fail{background:#c0392b}nav ol{columns:2;font-size:.92em}
code{background:#f0f3f6;padding:0 .25em;border-radius:3px}
"""


def _inline_html(text: str) -> str:
    out = html.escape(text)
    out = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", out)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", out)


#: a cell that is a number (optionally with a unit or a mark): such columns are right-aligned
_NUMERIC = re.compile(r"^(✗ )?[−\-+]?(\d[\d.,]*(e[−\-+]?\d+)?|∞|—)(\s?\S{1,12})?$")


def numeric_columns(table: Table) -> list[bool]:
    """Per column: True when every cell is a number (with at most a short unit), e.g. "1.5 kg"."""
    cols = len(table.headers)
    return [
        i > 0 and all(_NUMERIC.match(row[i].strip()) for row in table.rows if i < len(row) and row[i].strip())
        for i in range(cols)
    ]


def _table_html(table: Table) -> str:
    numeric = numeric_columns(table)

    def cls(i: int) -> str:
        return ' class="num"' if i < len(numeric) and numeric[i] else ""

    head = "".join(f"<th{cls(i)}>{_inline_html(h)}</th>" for i, h in enumerate(table.headers))
    rows = []
    for i, row in enumerate(table.rows):
        status = table.status[i] if i < len(table.status) else None
        cls_row = "" if status is None else (' class="pass"' if status else ' class="fail"')
        cells = "".join(f"<td{cls(j)}>{_inline_html(c)}</td>" for j, c in enumerate(row))
        rows.append(f"<tr{cls_row}>{cells}</tr>")
    caption = f"<caption>{_inline_html(table.caption)}</caption>" if table.caption else ""
    return f"<table>{caption}<thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"


def _block_html(block) -> str:
    if isinstance(block, Paragraph):
        return f"<p>{_inline_html(block.text)}</p>"
    if isinstance(block, Table):
        return _table_html(block)
    if isinstance(block, Figure):
        data = base64.b64encode(block.png).decode("ascii")
        return (
            f'<figure id="fig-{block.name}"><img alt="{html.escape(block.caption)}" '
            f'src="data:image/png;base64,{data}"><figcaption>{_inline_html(block.caption)}</figcaption></figure>'
        )
    if isinstance(block, Preformatted):
        pre = f"<pre>{html.escape(block.text)}</pre>"
        if block.summary:
            return f"<details><summary>{_inline_html(block.summary)}</summary>{pre}</details>"
        return pre
    raise TypeError(f"unknown block {type(block).__name__}")


def _section_html(section: Section, level: int) -> str:
    parts = [f'<h{level} id="{section.anchor}">{html.escape(section.title)}</h{level}>']
    parts += [_block_html(b) for b in section.blocks]
    parts += [_section_html(s, level + 1) for s in section.subsections]
    return "\n".join(parts)


def to_html(doc: Document) -> str:
    """A single self-contained HTML page (no external resources)."""
    verdict = "pass" if doc.passed else "fail"
    label = "ALL DESIGN CHECKS PASS" if doc.passed else "DESIGN CHECKS FAIL"
    nav = "".join(f'<li><a href="#{s.anchor}">{html.escape(s.title)}</a></li>' for s in doc.sections)
    body = "\n".join(_section_html(s, 2) for s in doc.sections)
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1"><title>{html.escape(doc.title)}</title>'
        f"<style>{_CSS}</style></head><body>\n<h1>{html.escape(doc.title)}</h1>\n"
        f'<p><span class="verdict {verdict}">{label}</span></p>\n<nav><ol>{nav}</ol></nav>\n{body}\n</body></html>\n'
    )


def _table_md(table: Table) -> str:
    def esc(cell: str) -> str:
        return cell.replace("|", "\\|")

    lines = ["| " + " | ".join(esc(h) for h in table.headers) + " |"]
    numeric = numeric_columns(table)
    lines.append("|" + "|".join("---:" if num else ":---" for num in numeric) + "|")
    for i, row in enumerate(table.rows):
        status = table.status[i] if i < len(table.status) else None
        mark = "" if status is None else ("✅ " if status else "❌ ")
        cells = [esc(c) for c in row]
        cells[0] = mark + cells[0]
        lines.append("| " + " | ".join(cells) + " |")
    if table.caption:
        lines.append("")
        lines.append(f"*{table.caption}*")
    return "\n".join(lines)


def _block_md(block) -> str:
    if isinstance(block, Paragraph):
        return block.text
    if isinstance(block, Table):
        return _table_md(block)
    if isinstance(block, Figure):
        return f"![{block.caption}]({FIGURE_DIR}/{block.name}.png)\n\n*{block.caption}*"
    if isinstance(block, Preformatted):
        lead = f"{block.summary}:\n\n" if block.summary else ""
        return lead + "```\n" + block.text.rstrip("\n") + "\n```"
    raise TypeError(f"unknown block {type(block).__name__}")


def _section_md(section: Section, level: int) -> str:
    parts = ["#" * level + " " + section.title]
    parts += [_block_md(b) for b in section.blocks]
    parts += [_section_md(s, level + 1) for s in section.subsections]
    return "\n\n".join(parts)


def to_markdown(doc: Document) -> str:
    """Markdown with figures referenced as `figures/<name>.png` beside the file."""
    verdict = "**ALL DESIGN CHECKS PASS**" if doc.passed else "**DESIGN CHECKS FAIL**"
    body = "\n\n".join(_section_md(s, 2) for s in doc.sections)
    return f"# {doc.title}\n\n{verdict}\n\n{body}\n"
