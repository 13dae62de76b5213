"""The configuration's own documentation: attribute docstrings of the settings dataclasses.

A setting is documented where it is defined, by the string literal after its field (units in
brackets). `commented_toml` puts those strings above each key of the TOML dump, so the file a
user edits says what every number is and in which unit.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import inspect
import re
import textwrap
import typing

__all__ = ["attribute_docs", "commented_toml"]


@functools.cache
def attribute_docs(cls: type) -> dict[str, str]:
    """{field name: its docstring (whitespace collapsed)} of a dataclass defined in a source file."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError):  # pragma: no cover - classes without source
        return {}
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    docs = {}
    for node, nxt in zip(body, body[1:], strict=False):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(nxt, ast.Expr)
            and isinstance(nxt.value, ast.Constant)
            and isinstance(nxt.value.value, str)
        ):
            docs[node.target.id] = " ".join(nxt.value.value.split())
    return docs


def _section_types(root: type) -> dict[tuple[str, ...], type]:
    """{TOML table path: dataclass} for `root` and every nested settings dataclass."""
    out: dict[tuple[str, ...], type] = {(): root}
    stack = [((), root)]
    while stack:
        path, cls = stack.pop()
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            t = hints.get(f.name)
            if dataclasses.is_dataclass(t):
                out[(*path, f.name)] = t
                stack.append(((*path, f.name), t))
    return out


_HEADER = re.compile(r"^\[([^\]]+)\]\s*$")
_KEY = re.compile(r"^([A-Za-z0-9_]+) = ")
_ARRAY = re.compile(r"= \[\n((?:    [^\n\[\]{}]*,\n)+)\]")


def commented_toml(root: type, text: str, width: int = 96) -> str:
    """`text` (tomli_w's dump of a `root` instance) with each key's docstring as a comment above
    it and short arrays of numbers on one line."""
    text = _ARRAY.sub(
        lambda m: "= [" + ", ".join(x.strip().rstrip(",") for x in m.group(1).splitlines()) + "]", text
    )
    sections = _section_types(root)
    path: tuple[str, ...] = ()
    out = []
    for line in text.splitlines():
        header = _HEADER.match(line)
        key = _KEY.match(line)
        if header:
            path = tuple(header.group(1).split("."))
            doc = (sections.get(path).__doc__ or "") if sections.get(path) else ""
            first = doc.strip().splitlines()[0] if doc.strip() else ""
            if first and not first.startswith(sections[path].__name__ + "("):
                out.extend("# " + w for w in textwrap.wrap(first, width - 2))
        elif key and path in sections:
            doc = attribute_docs(sections[path]).get(key.group(1))
            if doc:
                out.extend("# " + w for w in textwrap.wrap(doc, width - 2))
        out.append(line)
    return "\n".join(out) + "\n"
