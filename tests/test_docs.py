"""The documentation: it builds with warnings as errors, documents each subpackage's `__all__`,
and the values in docs/assumptions.rst are the configuration's defaults."""

from __future__ import annotations

import dataclasses
import importlib
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

import mlrt_design.config as config_module
from mlrt_design.config import Config

DOCS = Path(__file__).resolve().parent.parent / "docs"
NOTEBOOKS = sorted((DOCS.parent / "notebooks").glob("*.ipynb"))
SUBPACKAGES = (
    "config",
    "magnetics",
    "dynamics",
    "design",
    "sim",
    "study",
    "robustness",
    "measured",
    "calibration",
    "report",
    "export",
)

docutils_core = pytest.importorskip("docutils.core")
pytest.importorskip("sphinx")
pytest.importorskip("numpydoc")

# Unit of a table cell → factor to the unit the configuration key holds. Keys named *_hz
# and *_deg hold Hz and degrees (docs/units.rst); every other key holds SI.
UNITS = {
    "": 1.0,
    "mm": 1e-3,
    "µm": 1e-6,
    "m": 1.0,
    "mrad": 1e-3,
    "µrad": 1e-6,
    "rad": 1.0,
    "°": math.pi / 180,
    "%": 1e-2,
    "T": 1.0,
    "A": 1.0,
    "kg": 1.0,
    "kg·m²": 1.0,
    "m/s²": 1.0,
    "Hz": 1.0,
    "kHz": 1e3,
    "rad/s": 1.0,
    "s": 1.0,
    "samples": 1.0,
    "N": 1.0,
    "N/m": 1.0,
    "N·s/m": 1.0,
}
SUPERSCRIPTS = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")
NUMBER = re.compile(r"^([0-9]+(?:\.[0-9]+)?)(?:·10([⁻⁰¹²³⁴⁵⁶⁷⁸⁹]+))?\s*(.*)$")


def _quantity(cell: str, key: str) -> float:
    """The value of a table cell such as "60 mm" or "7.7·10⁻³ kg·m²" in the key's unit."""
    m = NUMBER.match(cell.strip())
    assert m, f"docs/assumptions.rst: {key}: cannot read {cell!r} as a number and a unit"
    value = float(m.group(1))
    if m.group(2):
        value *= 10.0 ** int(m.group(2).translate(SUPERSCRIPTS))
    unit = m.group(3).strip()
    assert unit in UNITS, f"docs/assumptions.rst: {key}: unit {unit!r} not known to this test"
    if key.endswith("_deg") and unit == "°":
        return value
    return value * UNITS[unit]


def _default(key: str):
    """The default of a configuration key ("magnets.r_inner") or a constant ("N_PHASES")."""
    if key.isupper():
        return getattr(config_module, key)
    obj = Config()
    for part in key.split("."):
        obj = getattr(obj, part)
    return obj


def _assumption_rows() -> list[tuple[str, str]]:
    """(configuration key, default cell) of every table row of docs/assumptions.rst."""
    import docutils.nodes as nodes

    doctree = docutils_core.publish_doctree(
        (DOCS / "assumptions.rst").read_text(encoding="utf-8"),
        settings_overrides={"report_level": 5, "halt_level": 5},
    )
    out = []
    for table in doctree.findall(nodes.table):
        for row in table.findall(nodes.row):
            cells = [entry.astext().strip() for entry in row.findall(nodes.entry)]
            if len(cells) < 3 or cells[2] == "configuration key":
                continue
            out.append((cells[2], cells[1]))
    return out


ROWS = _assumption_rows()


def test_assumptions_tables_are_read():
    # every table of the page has a configuration-key column; 60 rows as written
    keys = [k for k, _ in ROWS]
    assert len(keys) >= 50
    assert len(set(keys)) == len(keys), "a key appears twice in docs/assumptions.rst"
    for must in ("magnets.r_inner", "coils.turns", "mass.inertia_z", "simulation.noise.position"):
        assert must in keys


@pytest.mark.parametrize(("key", "cell"), ROWS, ids=[k for k, _ in ROWS])
def test_assumption_value_is_the_default(key, cell):
    default = _default(key)
    if isinstance(default, str):  # a method's name ("tustin"), quoted as the key holds it
        assert cell == default, f"docs/assumptions.rst says {key} = {cell!r}; Config() has {default!r}"
        return
    value = _quantity(cell, key)
    # The page quotes values rounded for reading (14° for a span stored as radians(14)):
    # 1e-9 relative is far below any rounding a person writes and far above float error.
    assert value == pytest.approx(float(default), rel=1e-9, abs=1e-15), (
        f"docs/assumptions.rst says {key} = {cell!r}; Config() has {default!r}"
    )


def test_assumptions_cover_every_geometry_and_mass_field():
    keys = {k for k, _ in ROWS}
    cfg = Config()
    for section in ("magnets", "mass"):
        for f in dataclasses.fields(getattr(cfg, section)):
            assert f"{section}.{f.name}" in keys, f"docs/assumptions.rst has no row for {section}.{f.name}"
    for f in dataclasses.fields(cfg.coils):
        if f.name != "winding_signs":  # a tuple, stated in the text below the table
            assert f"coils.{f.name}" in keys


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_api_page_documents_the_subpackage(name):
    text = (DOCS / "api" / f"{name}.rst").read_text(encoding="utf-8")
    assert f".. automodule:: mlrt_design.{name}" in text
    assert importlib.import_module(f"mlrt_design.{name}").__all__


def test_no_private_documents_cited():
    for path in DOCS.rglob("*"):
        if path.suffix in (".rst", ".md", ".py"):
            text = path.read_text(encoding="utf-8")
            assert not re.search(r"BRIEF|issue [0-9]", text), path


@pytest.fixture(scope="module")
def built_html(tmp_path_factory):
    out = tmp_path_factory.mktemp("docs-html")
    # -W: every warning fails the build; -E: a fresh environment, no cached pages.
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html", str(DOCS), str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    return proc, out


def test_docs_build_without_warnings(built_html):
    proc, _ = built_html
    assert proc.returncode == 0, proc.stderr[-4000:]


@pytest.mark.parametrize(
    "name",
    (
        *SUBPACKAGES,
        "plotting.geometry",
        "plotting.design",
        "plotting.simulation",
        "plotting.montecarlo",
        "plotting.sweep",
        "plotting.measured",
        "plotting.calibration",
        "plotting.deployment",
        "export.timing",
    ),
)
def test_every_public_name_is_documented(built_html, name):
    _, out = built_html
    page = out / "api" / f"{name.split('.')[0]}.html"
    assert page.exists()
    html_text = page.read_text(encoding="utf-8")
    module = importlib.import_module(f"mlrt_design.{name}")
    missing = [n for n in module.__all__ if f'id="mlrt_design.{name}.{n}"' not in html_text]
    assert not missing, f"mlrt_design.{name}: not on {page.name}: {missing}"


def test_errors_are_documented(built_html):
    import inspect

    import mlrt_design.errors as errors

    _, out = built_html
    html_text = (out / "api" / "errors.html").read_text(encoding="utf-8")
    classes = [n for n, o in vars(errors).items() if inspect.isclass(o) and o.__module__ == errors.__name__]
    assert "MlrtInputError" in classes
    missing = [n for n in classes if f'id="mlrt_design.errors.{n}"' not in html_text]
    assert not missing, f"mlrt_design.errors: not on errors.html: {missing}"


def test_notebooks_page_lists_every_notebook(built_html):
    _, out = built_html
    html_text = (out / "notebooks.html").read_text(encoding="utf-8")
    assert NOTEBOOKS
    missing = [p.stem for p in NOTEBOOKS if f'href="notebooks/{p.stem}.html"' not in html_text]
    assert not missing, f"notebooks.html links to no page of {missing}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_page_shows_its_stored_figures(built_html, path):
    # rendered from the outputs stored in the notebook (nb_execution_mode = "off"): a page
    # without an image means the notebook was committed without its outputs
    _, out = built_html
    page = out / "notebooks" / f"{path.stem}.html"
    assert page.exists(), f"no page for notebooks/{path.name}"
    images = re.findall(r'<img [^>]*src="([^"]+)"', page.read_text(encoding="utf-8"))
    assert images, f"{page.name} shows no image: are the notebook's outputs stored?"
    for src in images:
        assert (page.parent / src).resolve().is_file(), f"{page.name}: image {src} was not written"
