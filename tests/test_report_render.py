"""Report rendering (typed cells, templates) and the all-or-nothing writer (no design or simulation)."""

import base64

import pytest

from mlrt_design._atomic import write_files_atomically
from mlrt_design.errors import MlrtInputError
from mlrt_design.report.document import (
    Document,
    Figure,
    Flagged,
    Limit,
    Paragraph,
    Preformatted,
    Prose,
    Quantity,
    Section,
    Table,
    Text,
    Values,
)
from mlrt_design.report.render import prose_text, to_html, to_markdown

# The smallest valid PNG (1×1 transparent pixel).
PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNkYPhfDwAChwGA60e6kgAAAABJRU5ErkJggg=="
)


def _document(passed=True):
    section = Section("Checks", "checks").add(
        Paragraph("The **ILC** norm `‖Q(1−N_r G)‖∞` < 1."),
        Table(
            ("check", "value"),
            ((Text("ilc"), Quantity(0.95)), (Text("pm | sampled"), Quantity(66.1))),
            caption="c",
            status=(True, False),
        ),
        Figure("bode_z", PNG, "Bode of z"),
        Preformatted("a = 1 <b>"),
    )
    return Document("Report", passed, [section])


def test_html_is_self_contained_and_escaped():
    page = to_html(_document())
    assert "data:image/png;base64," in page
    assert 'src="http' not in page and "<link" not in page and "<script" not in page
    assert "&lt;b&gt;" in page  # preformatted text escaped
    assert '<tr class="fail">' in page and '<tr class="pass">' in page
    assert "<strong>ILC</strong>" in page


def test_html_autoescapes_text_from_the_data():
    """Text that reaches the page from a configuration or a result is escaped (autoescape on)."""
    doc = Document(
        "R <x>",
        True,
        [
            Section("S <s>", "s").add(
                Paragraph("<script>alert(1)</script>"),
                Table(("h <i>",), ((Text("<img src=x>"),),)),
            )
        ],
    )
    page = to_html(doc)
    assert "<script>" not in page and "<img src=x>" not in page and "<i>" not in page
    assert "&lt;script&gt;" in page and "&lt;img src=x&gt;" in page


def test_markdown_references_figures_beside_it():
    text = to_markdown(_document(passed=False))
    assert "![Bode of z](figures/bode_z.png)" in text
    assert "DESIGN CHECKS FAIL" in text
    assert "pm \\| sampled" in text  # pipes escaped inside cells
    assert "| ❌ pm \\| sampled | 66.1 |" in text


def test_atomic_writer_writes_everything(tmp_path):
    paths = write_files_atomically(tmp_path / "out", {"a.txt": b"1", "figures/b.png": PNG})
    assert [p.read_bytes() for p in paths] == [b"1", PNG]
    assert not [p for p in (tmp_path / "out").iterdir() if p.name.startswith(".report-tmp-")]


def test_atomic_writer_leaves_folder_untouched_on_failure(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_bytes(b"old")
    (out / "mine.txt").write_bytes(b"user file")

    with pytest.raises(TypeError):
        write_files_atomically(out, {"a.txt": b"new", "b.txt": object()})
    assert (out / "a.txt").read_bytes() == b"old"
    assert (out / "mine.txt").read_bytes() == b"user file"
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", "mine.txt"]


def test_atomic_writer_rejects_a_file_as_folder(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    with pytest.raises(MlrtInputError, match="`--out` must be a directory"):
        write_files_atomically(target, {"a.txt": b"1"})


def test_columns_align_by_cell_type_not_by_the_look_of_the_text():
    # "12 samples" looks like a number with a unit, "∞" like a number: as Text they stay left
    table = Table(
        ("axis", "θ", "K_p", "note", "looks numeric"),
        (
            (
                Text("x"),
                Quantity(2.5, "kg"),
                Quantity(1.164e4, "N/m"),
                Text("a sentence"),
                Text("12 samples"),
            ),
            (Text("α"), Quantity(0.0077, "kg·m²"), Quantity(float("inf")), Text("—"), Text("∞")),
        ),
    )
    assert table.numeric_columns() == [False, True, True, False, False]
    page = to_html(Document("r", True, [Section("s", "s").add(table)]))
    assert '<td class="num">2.5 kg</td>' in page and '<td class="num">∞</td>' in page
    assert "<td>12 samples</td>" in page and "<td>∞</td>" in page
    md = to_markdown(Document("r", True, [Section("s", "s").add(table)]))
    assert "|:---|---:|---:|:---|:---|" in md


def test_quantities_render_themselves():
    assert str(Quantity(1.5, "N")) == "1.5 N"
    assert str(Quantity(68.5, "°")) == "68.5°"
    assert str(Quantity(0.1357, "%", 3)) == "0.136 %"
    assert str(Quantity(-0.0123456)) == "−0.01235"
    assert str(Quantity(31.9671, digits=3, fixed=True)) == "31.967"
    assert str(Quantity(None, "µm")) == "—" and str(Quantity(float("nan"))) == "—"
    assert str(Quantity(float("-inf"), "dB")) == "−∞ dB"
    assert str(Quantity(6)) == "6"
    assert str(Values((Quantity(0.95, digits=4, fixed=True), Quantity(3.14, "Hz", 3)), sep=" at ")) == (
        "0.9500 at 3.14 Hz"
    )
    assert str(Flagged(Quantity(1.2), False)) == "✗ 1.2" and str(Flagged(Quantity(0.9), True)) == "0.9"


def test_check_limits_show_the_sense_the_check_carries():
    """The sense comes from the check (`design.Check.sense`), not from its name: the same name
    with another sense renders another limit."""
    from mlrt_design.design import Check
    from mlrt_design.report.sections_checks import check_view

    def limit(*args) -> str:
        return str(check_view(Check(*args)).limit)

    assert limit("z.pid.phase_margin", True, 68.5, [67.5, 69.5], "", "in") == "67.5 – 69.5"
    assert limit("z.pid.sampled.phase_margin", True, 64.7, 45.0, "", ">=") == "≥ 45"
    assert limit("wrench_map.rank", True, 6, 6, "", ">=") == "≥ 6"
    assert limit("z.ilc.lifted_norm", True, 0.96, 1.0, "", "<") == "< 1"
    assert limit("z.ilc.lifted_norm", True, 0.96, 1.0, "", ">=") == "≥ 1"
    assert isinstance(check_view(Check("a", True, 0.5, 1.0, "", "<")).limit, Limit)


def test_every_check_of_run_checks_carries_a_sense_that_agrees_with_passed():
    """The sense set in design/checks.py is the one `passed` was computed with."""
    import operator

    from mlrt_design.config import Config
    from mlrt_design.design import run_checks

    ops = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}
    bad = Config().replace(ilc={"k_p": 1.5})  # fails the ILC checks: both outcomes occur
    outcomes = set()
    for c in run_checks(bad).checks:
        if c.value is None:
            continue
        if c.sense == "in":
            meets = c.limit[0] <= c.value <= c.limit[1]
        else:
            meets = ops[c.sense](c.value, c.limit)
        assert meets == c.passed, c.name
        outcomes.add(c.passed)
    assert outcomes == {True, False}


def test_prose_templates_word_the_values_they_are_given():
    text = prose_text(Prose("checks_verdict", {"n_checks": 12, "n_failed": 0}))
    assert text == "**All 12 design checks pass** (the gate of `mlrt-design check`)."
    text = prose_text(Prose("checks_verdict", {"n_checks": 12, "n_failed": 3}))
    assert text.startswith("**3 of 12 design checks FAIL.**")
