"""Sphinx configuration of the mlrt-design API reference.

Build: ``python -m sphinx -W --keep-going -b html docs /tmp/mlrt-docs`` (the test suite does
the same in tests/test_docs.py). Every page is reStructuredText: Sphinx reads it without
an extra Markdown parser, and GitHub renders it as well. The notebooks of notebooks/ are pages
too (docs/notebooks.rst), read by myst-nb from their stored outputs, never executed here.
"""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import re
import shutil
import sys
import typing

from sphinx.util.docutils import SphinxDirective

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
    "myst_nb",
]

root_doc = "index"
# .rst pages and the notebooks; no Markdown pages (docs/assumptions.md is a pointer for GitHub
# readers to assumptions.rst, not a page of its own)
source_suffix = {".rst": "restructuredtext", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "assumptions.md"]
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


# The notebooks render from the outputs stored in them (tests/test_notebooks.py executes them
# and keeps them small): the build runs no kernel and stays fast, and a page shows what the
# notebook in the repository shows. Sphinx reads pages only under docs/, so the build copies
# notebooks/*.ipynb to docs/notebooks/ (ignored by git) before it looks for sources: unlike a
# symlink this works on every platform and in an sdist, and unlike a committed copy it cannot
# go stale. A file is rewritten only when it changed, so an incremental build rereads only
# the notebooks that did; copies of notebooks since removed are deleted.
nb_execution_mode = "off"
nb_merge_streams = True
myst_enable_extensions = ["dollarmath"]  # the notebooks' $…$ math, rendered by MathJax
_HERE = os.path.dirname(os.path.abspath(__file__))
_NOTEBOOKS_SRC = os.path.join(_HERE, "..", "notebooks")
_NOTEBOOKS_DST = os.path.join(_HERE, "notebooks")


def _copy_notebooks() -> None:
    os.makedirs(_NOTEBOOKS_DST, exist_ok=True)
    wanted = {n for n in os.listdir(_NOTEBOOKS_SRC) if n.endswith(".ipynb")}
    for name in os.listdir(_NOTEBOOKS_DST):
        if name.endswith(".ipynb") and name not in wanted:
            os.remove(os.path.join(_NOTEBOOKS_DST, name))
    for name in sorted(wanted):
        src, dst = os.path.join(_NOTEBOOKS_SRC, name), os.path.join(_NOTEBOOKS_DST, name)
        with open(src, "rb") as f:
            data = f.read()
        if os.path.exists(dst):
            with open(dst, "rb") as f:
                if f.read() == data:
                    continue
        shutil.copyfile(src, dst)


_copy_notebooks()


# The docstrings are plain text with math in Unicode: |x| is an absolute value and
# ‖·‖ a norm, never a reStructuredText substitution (no docstring of the package uses
# one, nor a grid table, whose borders this would break). Escape the bars outside inline
# literals before numpydoc (priority 500) reads them, so the pages show the docstrings as
# their authors wrote them.
_LITERAL = re.compile(r"(``.+?``|`[^`]+`)")


def _escape_bars(line: str) -> str:
    parts = _LITERAL.split(line)
    return "".join(p if i % 2 else p.replace("|", r"\|") for i, p in enumerate(parts))


def _plain_text_bars(app, what, name, obj, options, lines):
    lines[:] = [_escape_bars(line) for line in lines]


# A constant in a subpackage's ``__all__`` (``N_PHASES``, ``AXES``) is defined in one of its
# modules with a ``#:`` doc comment, which autodoc looks for only in the package's
# ``__init__``, so ``automodule`` leaves such constants out. The directive
# ``.. public-data:: package`` documents every non-class, non-function name of the
# package's ``__all__`` with ``autodata``, and ``_data_doc_comment`` finds its comment.
# Constants with a doc comment in the ``__init__`` itself are automodule's already.
class PublicData(SphinxDirective):
    required_arguments = 1

    def run(self):
        from sphinx.pycode import ModuleAnalyzer

        package = self.arguments[0]
        module = importlib.import_module(package)
        own = ModuleAnalyzer.for_module(package).find_attr_docs()
        lines = [
            f".. autodata:: {package}.{name}"
            for name in module.__all__
            if ("", name) not in own
            and (
                not (inspect.isclass(getattr(module, name)) or callable(getattr(module, name)))
                or typing.get_origin(getattr(module, name)) is not None
            )
        ]
        return self.parse_text_to_nodes("\n\n".join(lines)) if lines else []


def _doc_comment(package: str, name: str) -> list[str]:
    """The ``#:`` comment of `name` in the module of `package` that defines it."""
    from sphinx.pycode import ModuleAnalyzer

    pkg = importlib.import_module(package)
    for info in pkgutil.iter_modules(getattr(pkg, "__path__", []), package + "."):
        module = importlib.import_module(info.name)
        if vars(module).get(name, object()) is getattr(pkg, name, None):
            docs = ModuleAnalyzer.for_module(info.name).find_attr_docs()
            if ("", name) in docs:
                return [line for line in docs[("", name)] if line is not None]
    return []


def _data_doc_comment(app, what, name, obj, options, lines):
    if what != "data":
        return
    package, _, attr = name.rpartition(".")
    comment = _doc_comment(package, attr)
    type_doc = (type(obj).__doc__ or "").strip().splitlines()
    if comment:
        lines[:] = comment
    elif lines and type_doc and lines[0].strip() == type_doc[0].strip():
        lines[:] = []  # the docstring of int or tuple says nothing about this constant


def setup(app):
    app.add_directive("public-data", PublicData)
    app.connect("autodoc-process-docstring", _data_doc_comment, priority=300)
    app.connect("autodoc-process-docstring", _plain_text_bars, priority=400)
