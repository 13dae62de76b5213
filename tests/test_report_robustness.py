"""The report's robustness section (`mlrt-design report --montecarlo N`) follows its study.

A real Monte-Carlo study of a few built tables is run once; the section's numbers must be its
summary.json's (the yield and interval, the quantiles of each metric on its worst axis, the
worst sample's index), the report's study folder is resumed when it holds the same study and
replaced when it holds another, and results.json carries the summary.
"""

from __future__ import annotations

import json

import pytest

from mlrt_design.config import Config
from mlrt_design.report.collect import run_robustness
from mlrt_design.report.document import Document, Quantity
from mlrt_design.report.render import to_markdown
from mlrt_design.report.sections_robustness import metric_families, robustness_section
from mlrt_design.study import StudyStore

N = 4


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "montecarlo"
    return out, run_robustness(Config(), N, out)


class _Data:
    """The field of `ReportData` the section reads."""

    def __init__(self, result):
        self.robustness = result


def test_the_section_shows_the_studys_yield_and_distributions(study):
    out, result = study
    s = result.summary
    assert s == json.loads((out / "summary.json").read_text())
    sec = robustness_section(_Data(result), {})
    text = to_markdown(Document("t", True, [sec]))
    y = s["yield"]
    assert f"**Yield: {y['passed']} of {N} tables ({Quantity(100 * y['fraction'], '%', 3)})" in text
    assert f"interval {Quantity(100 * y['low'], '%', 3)} – {Quantity(100 * y['high'], '%', 3)}" in text
    table = next(b for b in sec.blocks if getattr(b, "headers", ())[:1] == ("metric",))
    families = metric_families(s)
    assert [row[0].text for row in table.rows] == [f["family"] for f in families]
    for row, fam in zip(table.rows, families, strict=True):
        column = s["metrics"][fam["column"]]["quantiles"]
        factor = 1e6 if fam["family"].endswith((".e_rms", ".e_max")) else 1.0
        assert row[3].value == pytest.approx(column["0.5"] * factor)
        assert row[6].value == s["worst"][fam["column"]][0]["index"]
    assert robustness_section(_Data(None), {}) is None


def test_the_worst_axis_is_the_one_nearest_its_limit(study):
    _, result = study
    s = result.summary
    for fam in metric_families(s):
        meta = fam["limit"]
        if not meta or meta["sense"] not in ("<", "<="):
            continue
        # a "<" metric: no other axis's worst sample is higher
        peers = [c for c in s["metrics"] if c.endswith("." + fam["family"]) or c == fam["column"]]
        worst = max(s["worst"][c][0]["value"] for c in peers)
        assert fam["worst"]["value"] == worst


def test_without_failures_the_ranking_is_of_the_metrics_nearest_their_limits(study):
    _, result = study
    s = result.summary
    sec = robustness_section(_Data(result), {})
    table = next(b for b in sec.blocks if getattr(b, "headers", ())[:2] == ("metric or check", "tolerance"))
    if any(v["passed"] < N for v in s["checks"].values()):
        pytest.skip("a check failed on one of the sampled tables: the failing-check ranking is shown")
    assert "nearest their limits" in table.caption
    shown = {row[0].text for row in table.rows}
    assert 0 < len(shown) <= 3
    for row in table.rows:
        ranking = s["sensitivity_metrics"]["m." + row[0].text]
        entry = next(r for r in ranking if r["input"] == "tol." + row[1].text)
        assert row[2].value == entry["rho"] and row[4].value == entry["n"] == N


def test_the_reports_study_folder_is_resumed_or_replaced(study, tmp_path):
    import shutil

    out, result = study
    folder = tmp_path / "montecarlo"
    shutil.copytree(out, folder)
    stamps = {p.name: p.stat().st_mtime_ns for p in StudyStore(folder).done_chunks().values()}
    again = run_robustness(Config(), N, folder)
    assert {p.name: p.stat().st_mtime_ns for p in StudyStore(folder).done_chunks().values()} == stamps
    assert again.summary["yield"] == result.summary["yield"]
    # another size: the old rows are replaced, not mixed in
    other = run_robustness(Config(), 2, folder)
    assert other.summary["samples"] == 2 and StudyStore(folder).read_manifest()["size"] == 2


def test_results_json_carries_the_summary(study):
    from mlrt_design.report.results import results_dict

    _, result = study

    class Stub:
        """Only what results_dict reads besides the robustness fields is stubbed."""

    data = Stub()
    data.robustness = result
    data.checks = type("C", (), {"ok": True, "to_dict": lambda self: {"checks": []}})()
    data.paper = type("P", (), {"diverged": (), "to_dict": lambda self: {}})()
    data.force_constants, data.field_accuracy = {}, None
    data.coupling = type("K", (), {"to_dict": lambda self: {}})()
    data.comparisons, data.provenance, data.timing = [], {}, {}
    data.passed = True  # ReportData.passed: the checks and, when given, those on a measured FRF
    doc = results_dict(data, generated="now", files=[])
    assert doc["robustness"]["yield"] == result.summary["yield"]


def test_report_cli_refuses_workers_without_montecarlo(tmp_path, capsys):
    from mlrt_design.cli import main

    # --workers runs the Monte-Carlo study and the calibration's starts: with neither, it is refused
    assert main(["report", "--out", str(tmp_path / "r"), "--workers", "2", "--no-calibrated"]) == 2
    assert "given with --montecarlo N" in capsys.readouterr().err
    assert main(["report", "--out", str(tmp_path / "r"), "--montecarlo", "0"]) == 2
    assert "`--montecarlo` must be an integer >= 1" in capsys.readouterr().err
