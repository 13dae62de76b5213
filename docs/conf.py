"""Sphinx configuration of the mlrt-design API reference.

Build: ``python -m sphinx -W --keep-going -b html docs /tmp/mlrt-docs`` (the test suite does
the same in tests/test_docs.py). Every page is reStructuredText: Sphinx reads it without
an extra Markdown parser, and GitHub renders it as well.
"""

from __future__ import annotations

import os
import re
import sys

# Document the tree this file belongs to, not whatever copy of the package is installed.
sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..")))

project = "mlrt-design"
author = "mlrt-design contributors"
copyright = "2026, mlrt-design contributors"
release = "0.1.0"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
]

root_doc = "index"
exclude_patterns = ["_build"]
templates_path: list[str] = []
html_theme = "alabaster"
html_static_path: list[str] = []

# The API pages list exactly each subpackage's ``__all__`` (autodoc honours it for
# ``:members:``); members of classes are listed by autodoc itself, not by numpydoc's
# autosummary tables, which would need a stub page per attribute.
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry types with their units
autosummary_generate = False
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False


# The docstrings are plain text with math in Unicode: |x| is an absolute value and
# ‖·‖ a norm, never a reStructuredText substitution (no docstring of the package uses
# one). Escape the bars outside inline literals before numpydoc (priority 500) reads
# them, so the pages show the docstrings as their authors wrote them.
_LITERAL = re.compile(r"(``.+?``|`[^`]+`)")


def _escape_bars(line: str) -> str:
    parts = _LITERAL.split(line)
    return "".join(p if i % 2 else p.replace("|", r"\|") for i, p in enumerate(parts))


def _plain_text_bars(app, what, name, obj, options, lines):
    lines[:] = [_escape_bars(line) for line in lines]


def setup(app):
    app.connect("autodoc-process-docstring", _plain_text_bars, priority=400)
