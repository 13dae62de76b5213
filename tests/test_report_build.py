"""The stability report end to end on a reduced experiment suite (the full suite: test_report_regenerate).

The reduced suite (the two undisturbed tracks, M1–M4, CasADi's virtual machine instead of
compiled C so no compiler run is timed here) exercises every section; the design part is the
full one. The coupling analysis runs on a 2-point instead of a 3-point grid per coordinate
(64 poses instead of 729; the same code path, 10× faster). Numbers in the HTML are compared
with the result objects they come from.
"""

import html
import importlib
import json
import re

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.report import write_report
from mlrt_design.report.document import number_text as fmt

collect_module = importlib.import_module("mlrt_design.report.collect")

SCENARIOS = ("track1-none", "track2-none")
SECTION_ORDER = [
    "Design checks",
    "Configuration and assumptions",
    "Magnetic model and allocation",
    "PID loops",
    "Disturbance observer",
    "ILC convergence",
    "Experiments",
    "Provenance",
]


def _vm(config: Config) -> Config:
    return config.replace(simulation={"codegen": False})


def _coarse_coupling(config):
    import time

    from mlrt_design.dynamics import coupling_analysis

    t = time.perf_counter()
    return coupling_analysis(config, grid_points=2), time.perf_counter() - t


@pytest.fixture(autouse=True, scope="module")
def coarse_coupling():
    mp = pytest.MonkeyPatch()
    mp.setattr(collect_module, "_timed_coupling", _coarse_coupling)
    yield
    mp.undo()


@pytest.fixture(scope="module")
def report(tmp_path_factory, coarse_coupling):
    out = tmp_path_factory.mktemp("report")
    outcome = write_report(_vm(Config()), out, scenarios=SCENARIOS)
    page = (out / "stability_report.html").read_text(encoding="utf-8")
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    return out, outcome, page, results


def _text(page: str) -> str:
    """The page's visible text (tags removed, entities decoded)."""
    return html.unescape(re.sub(r"<[^>]+>", " ", page))


def test_writes_the_three_files_and_every_figure(report):
    out, outcome, page, results = report
    for name in ("stability_report.html", "stability_report.md", "results.json"):
        assert (out / name).is_file()
    markdown = (out / "stability_report.md").read_text(encoding="utf-8")
    linked = re.findall(r"\]\((figures/[^)]+\.png)\)", markdown)
    assert linked and all((out / rel).is_file() for rel in linked)
    assert page.count('src="data:image/png;base64,') == len(linked)
    assert sorted(results["files"]) == sorted(
        ["stability_report.html", "stability_report.md", "results.json", *linked]
    )
    assert outcome.passed and results["ok"]


def test_html_is_self_contained_and_reasonably_small(report):
    _, _, page, _ = report
    assert not re.search(r"""(src|href)=["'](https?:|//|file:)""", page)
    assert "<script" not in page and "<link" not in page
    assert len(page.encode()) < 5e6  # a few MB at most: one self-contained page a browser opens at once


def test_sections_in_the_order_an_engineer_reads_them(report):
    _, _, page, _ = report
    titles = [html.unescape(t) for t in re.findall(r'<h2 id="[^"]+">(.+?)</h2>', page)]
    assert titles == SECTION_ORDER
    # the verdict is the first thing on the page, before any section
    assert page.index("ALL DESIGN CHECKS PASS") < page.index("<h2")


def test_every_check_is_in_the_summary_with_its_value(report):
    _, outcome, page, _ = report
    summary = _text(page[page.index('id="checks"') : page.index('id="configuration"')])
    checks = outcome.data.checks
    for c in checks.checks:
        head, _, kind = c.name.partition(".")
        assert (kind if head in checks.axes else c.name) in summary
        assert fmt(c.value) in summary


def test_numbers_in_the_page_and_json_are_the_result_objects(report):
    _, outcome, page, results = report
    data = outcome.data
    text = _text(page)
    z = data.checks.axes["z"]
    assert results["design"]["axes"]["z"]["pid"]["phase_margin_deg"] == z.pid.continuous.phase_margin_deg
    assert fmt(z.pid.sampled.phase_margin_deg) in text
    assert f"{z.pid.gains.kp:.4g} N/m" in text
    assert f"{z.ilc.lifted_norm:.4f}" in text
    assert fmt(data.force_constants.peak_vertical_force_constant) in text
    # experiment tables: the PaperResult's own cells, row by row
    for key in data.paper.table_keys():
        _, rows = data.paper.table(key)
        for row in rows:
            assert re.search(r"\s+".join(re.escape(c) for c in row), text), row
    runs = {(r["controller"], r["scenario"]): r for r in results["experiments"]["runs"]}
    assert set(runs) == {(c, s) for c in ("M1", "M2", "M3", "M4") for s in SCENARIOS}
    m4 = data.paper.get("M4", "track1-none")
    assert runs[("M4", "track1-none")]["trial_e_rms"] == list(m4.trial_e_rms)


def test_predicted_and_simulated_convergence_side_by_side(report):
    _, outcome, page, results = report
    comparisons = results["ilc_convergence"]
    assert {(c["controller"], c["scenario"]) for c in comparisons} == {
        (c, s) for c in ("M3", "M4") for s in SCENARIOS
    }
    for c in comparisons:
        run = outcome.data.paper.get(c["controller"], c["scenario"])
        assert c["simulated_trial_e_rms"] == list(run.trial_e_rms)
        assert len(c["predicted_trial_e_rms"]) == len(run.trial_e_rms)
        # the prediction starts from the error without learning and falls (λ < 1 at 0.5 Hz)
        assert c["predicted_trial_e_rms"][0] == pytest.approx(c["e0"], rel=1e-12)
        assert c["predicted_trial_e_rms"][-1] < c["predicted_trial_e_rms"][0]
    assert 'id="fig-ilc_predicted_vs_simulated"' in page


def test_clean_convergence_agrees_with_the_prediction(report):
    """In the clean configuration (the analysed linear loop) simulation and prediction agree per trial.

    Tolerance 1 % on trials 2–N, that of tests/test_sim_evidence.py (same configuration): what
    remains there is the start from rest (trial 1 is ~1.7 % off its periodic steady state at the
    defaults, learned away to ~0.2 % later) and rounding, so 1 % leaves a margin of ~5× while a
    wrong λ, ρ∞ or e_0 (or the default runs put in by mistake: 40–500 % off) fails it.
    """
    _, outcome, page, results = report
    text = _text(page)
    worst = 0.0
    for c in results["ilc_convergence"]:
        clean = c["clean"]
        predicted = np.array(clean["predicted_trial_e_rms"])
        simulated = np.array(clean["simulated_trial_e_rms"])
        deviation = simulated / predicted - 1.0
        assert clean["relative_deviation"] == pytest.approx(list(deviation), rel=1e-12)
        assert clean["max_relative_deviation_after_first_trial"] == np.max(np.abs(deviation[1:]))
        assert np.all(np.abs(deviation[1:]) < 0.01)
        assert abs(deviation[0]) < 0.05  # trial 1 starts at rest (see above): a few % at most
        # the error falls trial by trial: not a flat curve matched by a flat prediction
        assert simulated[-1] < 0.7 * simulated[0]
        # the default table adds noise, lag and mismatch to the analysed loop: more error, never less
        assert c["simulated_trial_e_rms"][-1] > simulated[-1]
        assert c["last_trial_excess_over_clean"] == pytest.approx(
            c["simulated_trial_e_rms"][-1] - simulated[-1]
        )
        worst = max(worst, clean["max_relative_deviation_after_first_trial"])
    # the page states the measured agreement, computed from the same runs
    assert f"within {100 * worst:.2g} %" in text
