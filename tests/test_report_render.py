"""Report rendering and the all-or-nothing writer (no design or simulation needed)."""

import base64

import pytest

from mlrt_design.errors import MlrtInputError
from mlrt_design.report.atomic import write_files_atomically
from mlrt_design.report.document import Document, Figure, Paragraph, Preformatted, Section, Table
from mlrt_design.report.render import to_html, to_markdown

# The smallest valid PNG (1×1 transparent pixel).
PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNkYPhfDwAChwGA60e6kgAAAABJRU5ErkJggg=="
)


def _document(passed=True):
    section = Section("Checks", "checks").add(
        Paragraph("The **ILC** norm `‖Q(1−N_r G)‖∞` < 1."),
        Table(
            ("check", "value"), (("ilc", "0.95"), ("pm | sampled", "66.1")), caption="c", status=(True, False)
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


def test_markdown_references_figures_beside_it():
    text = to_markdown(_document(passed=False))
    assert "![Bode of z](figures/bode_z.png)" in text
    assert "DESIGN CHECKS FAIL" in text
    assert "pm \\| sampled" in text  # pipes escaped inside cells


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


def test_numeric_columns_are_right_aligned_text_columns_left():
    from mlrt_design.report.render import numeric_columns

    table = Table(
        ("axis", "θ", "K_p", "note"),
        (("x", "2.5 kg", "1.164e+04 N/m", "a sentence, not a number"), ("α", "0.0077 kg·m²", "∞", "—")),
    )
    assert numeric_columns(table) == [False, True, True, False]
    assert '<td class="num">2.5 kg</td>' in to_html(Document("r", True, [Section("s", "s").add(table)]))


def test_check_limits_show_their_sense():
    from mlrt_design.design import Check
    from mlrt_design.report.content import limit_text

    assert limit_text(Check("z.pid.phase_margin", True, 68.5, [67.5, 69.5], "")) == "67.5 – 69.5"
    assert limit_text(Check("z.pid.sampled.phase_margin", True, 64.7, 45.0, "at least the limit")) == "≥ 45"
    assert limit_text(Check("wrench_map.rank", True, 6, 6, "")) == "≥ 6"
    assert limit_text(Check("z.ilc.lifted_norm", True, 0.96, 1.0, "largest singular value")) == "< 1"
