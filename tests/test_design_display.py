"""The design results show themselves: `_repr_html_` holds their key numbers, `to_pandas` their rows.

The numbers compared are the results' own attributes, formatted as the table formats them
(four significant digits), so a table that drops, mislabels or misformats a value fails.
"""

from __future__ import annotations

import html
import math

import pytest

from mlrt_design._display import format_value, html_table, key_numbers_html
from mlrt_design.design import run_checks

pd = pytest.importorskip("pandas")


@pytest.fixture(scope="module")
def report(default_config):
    return run_checks(default_config)


def _cells(text: str) -> list[str]:
    """The unescaped text of every <td> of an HTML table."""
    out, rest = [], text
    while "<td>" in rest:
        start = rest.index("<td>") + 4
        end = rest.index("</td>", start)
        out.append(html.unescape(rest[start:end]))
        rest = rest[end:]
    return out


def test_format_value():
    assert format_value(0.000757912) == "0.0007579"
    assert format_value(11640.2) == "1.164e+04"
    assert format_value(True) == "yes" and format_value(False) == "no"
    assert format_value(None) == "—"
    assert format_value(math.inf) == "∞" and format_value(-math.inf) == "−∞"
    assert format_value(math.nan) == "nan"
    assert format_value(6) == "6"
    assert format_value([67.5, 69.5]) == "[67.5, 69.5]"


def test_html_table_escapes_every_cell():
    text = html_table(("a<b",), [("<script>",)], caption="x & y", notes=("1 < 2",))
    assert "<script>" not in text
    assert "&lt;script&gt;" in text and "x &amp; y" in text and "1 &lt; 2" in text
    assert "a&lt;b" in text


def test_key_numbers_rows_are_quantity_value_unit():
    text = key_numbers_html("caption", [("gap", 3.0e-3, "m")])
    assert _cells(text) == ["gap", "0.003", "m"]


def test_check_report_html_has_one_row_per_check(report):
    text = report._repr_html_()
    cells = _cells(text)
    assert len(cells) == 5 * len(report.checks)
    for k, c in enumerate(report.checks):
        row = cells[5 * k : 5 * k + 5]
        assert row[0] == c.name
        assert row[1] == format_value(c.value)
        assert row[2] == format_value(c.limit)
        assert row[3] == ("yes" if c.passed else "no")
    assert f"{len(report.checks)} passed" in text if report.ok else "failed" in text
    for note in report.notes:
        assert html.escape(note) in text


def test_check_report_to_pandas(report):
    frame = report.to_pandas()
    assert list(frame.index) == [c.name for c in report.checks]
    assert list(frame.columns) == ["value", "limit", "passed", "description"]
    for c in report.checks:
        assert frame.loc[c.name, "passed"] == c.passed
        assert frame.loc[c.name, "value"] == c.value or (
            c.value is None and pd.isna(frame.loc[c.name, "value"])
        )


def test_pid_html_holds_gains_and_margins(report):
    pid = report.axes["z"].pid
    cells = _cells(pid._repr_html_())
    for value in (
        pid.gains.kp,
        pid.gains.ki,
        pid.gains.kd,
        pid.gains.tf,
        pid.continuous.crossover_hz,
        pid.continuous.phase_margin_deg,
        pid.sampled.phase_margin_deg,
        pid.overshoot_pct,
    ):
        assert format_value(value) in cells
    # the translational axis's gains carry force-per-length units
    i = cells.index("kp")
    assert cells[i + 2] == "N/m"
    alpha = report.axes["alpha"].pid
    a_cells = _cells(alpha._repr_html_())
    assert a_cells[a_cells.index("kp") + 2] == "N·m/rad"


def test_pid_to_pandas_is_the_method_table(report):
    pid = report.axes["z"].pid
    frame = pid.to_pandas()
    rows = pid.method_table()
    assert list(frame.index) == [r["method"] for r in rows]
    assert frame.loc["continuous", "phase_margin_deg"] == pytest.approx(pid.continuous.phase_margin_deg)
    assert frame.loc[pid.discretization, "crossover_hz"] == pytest.approx(pid.sampled.crossover_hz)


def test_dob_html_and_frame(report):
    dob = report.axes["z"].dob
    cells = _cells(dob._repr_html_())
    for value in (dob.sigma, dob.bandwidth_hz, dob.configured.max_sigma_ms, *dob.configured.rejection_ratio):
        assert format_value(value) in cells
    assert cells[cells.index("observer gain σ") + 2] == "rad/s"
    frame = dob.to_pandas()
    assert len(frame) == dob.frequencies_hz.size
    assert frame.iloc[:, 1].to_numpy() == pytest.approx(dob.rejection_dob)


def test_ilc_html_and_frame(report):
    ilc = report.axes["z"].ilc
    cells = _cells(ilc._repr_html_())
    for value in (ilc.continuous.norm, ilc.sampled.norm, ilc.sampled_with_dob.norm, ilc.predicted_ratio[-1]):
        assert format_value(value) in cells
    for x in ilc.lifted:
        assert format_value(x.norm) in cells
    frame = ilc.to_pandas()
    assert list(frame.columns) == ["continuous", "sampled", "sampled_with_dob"]
    assert frame["sampled_with_dob"].to_numpy() == pytest.approx(ilc.factor_sampled_dob)
    assert frame.index.to_numpy() == pytest.approx(ilc.frequencies_hz)


def test_axis_design_html(report):
    d = report.axes["gamma"]
    cells = _cells(d._repr_html_())
    assert format_value(d.theta) in cells
    assert cells[cells.index(format_value(d.theta)) + 1] == "kg·m²"
    assert format_value(d.ilc.lifted_norm) in cells
    assert format_value(d.dob.sigma) in cells


def test_sigma_sweep_one_row_per_sigma(report):
    sweep = report.axes["z"].dob.sweep
    frame = sweep.to_pandas()
    assert frame.index.to_numpy() == pytest.approx(sweep.sigma)
    assert frame["phase_margin_deg"].to_numpy() == pytest.approx(sweep.phase_margin_deg)
    assert frame["stable_delay_1"].tolist() == sweep.stable_delay_1.tolist()
    cells = _cells(sweep._repr_html_())
    assert len(cells) == 7 * sweep.sigma.size
    assert cells[0] == format_value(sweep.sigma[0])


def test_to_pandas_without_pandas_says_how_to_get_it(report, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "pandas", None)  # makes `import pandas` raise ImportError
    with pytest.raises(ImportError, match="pip install pandas"):
        report.to_pandas()
    # the HTML table needs no pandas
    assert "<table" in report._repr_html_()
