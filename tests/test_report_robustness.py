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
from mlrt_design.report.collect import montecarlo_sensitivity, run_robustness
from mlrt_design.report.document import Document, Quantity
from mlrt_design.report.render import to_markdown
from mlrt_design.report.sections_robustness import metric_families, robustness_section
from mlrt_design.study import StudyStore

N = 4


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "montecarlo"
    result, ranking = run_robustness(Config(), N, out)
    return out, result, ranking


class _Data:
    """The two fields of `ReportData` the section reads."""

    def __init__(self, result, ranking):
        self.robustness, self.robustness_sensitivity = result, ranking


def test_the_section_shows_the_studys_yield_and_distributions(study):
    out, result, ranking = study
    s = result.summary
    assert s == json.loads((out / "summary.json").read_text())
    sec = robustness_section(_Data(result, ranking), {})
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
    assert robustness_section(_Data(None, None), {}) is None


def test_the_worst_axis_is_the_one_nearest_its_limit(study):
    _, result, _ = study
    s = result.summary
    for fam in metric_families(s):
        meta = fam["limit"]
        if not meta or meta["sense"] not in ("<", "<="):
            continue
        # a "<" metric: no other axis's worst sample is higher
        peers = [c for c in s["metrics"] if c.endswith("." + fam["family"]) or c == fam["column"]]
        worst = max(s["worst"][c][0]["value"] for c in peers)
        assert fam["worst"]["value"] == worst


def test_ranking_near_the_limits_is_the_study_engines_spearman(study):
    out, result, ranking = study
    from mlrt_design.study import sensitivity

    inputs = [c for c in StudyStore(out).column_names() if c.startswith("tol.")]
    assert ranking == sensitivity(out, inputs, list(ranking))
    assert ranking == montecarlo_sensitivity(result)
    assert 0 < len(ranking) <= 3


def test_the_reports_study_folder_is_resumed_or_replaced(study, tmp_path):
    import shutil

    out, result, _ = study
    folder = tmp_path / "montecarlo"
    shutil.copytree(out, folder)
    stamps = {p.name: p.stat().st_mtime_ns for p in StudyStore(folder).done_chunks().values()}
    again, _ = run_robustness(Config(), N, folder)
    assert {p.name: p.stat().st_mtime_ns for p in StudyStore(folder).done_chunks().values()} == stamps
    assert again.summary["yield"] == result.summary["yield"]
    # another size: the old rows are replaced, not mixed in
    other, _ = run_robustness(Config(), 2, folder)
    assert other.summary["samples"] == 2 and StudyStore(folder).read_manifest()["size"] == 2


def test_results_json_carries_the_summary(study):
    from mlrt_design.report.results import results_dict

    _, result, ranking = study

    class Stub:
        """Only what results_dict reads besides the robustness fields is stubbed."""

    data = Stub()
    data.robustness, data.robustness_sensitivity = result, ranking
    data.checks = type("C", (), {"ok": True, "to_dict": lambda self: {"checks": []}})()
    data.paper = type("P", (), {"diverged": (), "to_dict": lambda self: {}})()
    data.force_constants, data.field_accuracy = {}, None
    data.coupling = type("K", (), {"to_dict": lambda self: {}})()
    data.comparisons, data.provenance, data.timing = [], {}, {}
    doc = results_dict(data, generated="now", files=[])
    assert doc["robustness"]["summary"]["yield"] == result.summary["yield"]


def test_report_cli_refuses_workers_without_montecarlo(tmp_path, capsys):
    from mlrt_design.cli import main

    assert main(["report", "--out", str(tmp_path / "r"), "--workers", "2"]) == 2
    assert "given with --montecarlo N" in capsys.readouterr().err
    assert main(["report", "--out", str(tmp_path / "r"), "--montecarlo", "0"]) == 2
    assert "`--montecarlo` must be an integer >= 1" in capsys.readouterr().err
