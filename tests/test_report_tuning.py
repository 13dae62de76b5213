"""The report's comparison of the configured and the tuned design (report --tuned), on a reduced
suite (M1 and M3 on track1-none and track1-complex): its numbers come from the result objects, its learning
curves agree with the synthesis's figures, and the default report has no such section.

No assertion here reads the coupling analysis: it is computed once, on a 2-point grid per
coordinate (the same code path as the report's 3-point grid, test_report_build), for the one
configuration both `collect`s here use, and handed to them.
"""

import importlib
import json

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.report.collect import collect
from mlrt_design.report.document import Table
from mlrt_design.report.sections_tuning import tuning_section
from mlrt_design.report.tuned import learning_curves
from mlrt_design.report.writer import build_report_files

collect_module = importlib.import_module("mlrt_design.report.collect")
CONTROLLERS = ("M1", "M3")
SCENARIOS = ("track1-none", "track1-complex")  # comparisons need an undisturbed track


CONFIG = Config().replace(simulation={"codegen": False})


@pytest.fixture(scope="module", autouse=True)
def coarse_coupling():
    from mlrt_design.dynamics import coupling_analysis

    coupling = coupling_analysis(CONFIG, grid_points=2)

    def once(config):
        assert config == CONFIG, "the coupling analysis handed over is the one of CONFIG"
        return coupling, 0.0

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(collect_module, "_timed_coupling", once)
        yield


@pytest.fixture(scope="module")
def data():
    return collect(CONFIG, controllers=CONTROLLERS, scenarios=SCENARIOS, tuned=True)


def test_section_tables_come_from_the_results(data):
    from mlrt_design.report import ReportOptions

    # the keywords made one options object, kept with the data
    assert data.options == ReportOptions(controllers=CONTROLLERS, scenarios=SCENARIOS, tuned=True)
    sec = tuning_section(data, {})
    assert sec.title == "The configured design and the tuned design"  # codegen off: not the defaults
    tables = [b for b in sec.blocks if isinstance(b, Table)]
    changed = {str(r[0]): (r[1].value, r[2].value) for r in tables[0].rows}
    assert changed == {k: (float(a), float(b)) for k, a, b in data.tuning.result.changed()}
    # the M1–M4 table: configured beside tuned, each the run's last-trial e_RMS in µm
    runs = tables[-1]
    assert [h.split(" ")[0] for h in runs.headers[1:]] == [s for s in SCENARIOS for _ in (0, 1)]
    for row in runs.rows:
        c = str(row[0])
        for i, s in enumerate(SCENARIOS):
            conf = data.paper.get(c, s).e_rms * 1e6
            tuned = data.tuning.paper.get(c, s).e_rms * 1e6
            assert (row[1 + 2 * i].value, row[2 + 2 * i].value) == pytest.approx((conf, tuned), rel=1e-12)
    # the evidence target on this table: the tuned M3 at ≤ 5 % of M1
    m1 = data.tuning.paper.get("M1", "track1-complex").e_rms
    m3 = data.tuning.paper.get("M3", "track1-complex").e_rms
    assert m3 <= 0.05 * m1


def test_learning_curves_agree_with_the_synthesis(data):
    t = data.tuning
    band = t.frequencies_hz <= t.band_hz
    tuned_nominal, tuned_worst = t.curves["tuned"]
    conf_nominal, _ = t.curves["configured"]
    # the synthesis's own figure (111 band points) against this 300-point log grid: 1 %
    assert tuned_nominal[band].max() == pytest.approx(
        t.result.learning.after["learning_factor_band"], rel=0.01
    )
    assert conf_nominal[band].max() == pytest.approx(0.95, abs=0.005)  # 1 − k_ip of Eq. 18
    assert tuned_worst.max() == pytest.approx(t.result.learning.after["sampled_norm_family"], rel=0.01)
    assert np.all(tuned_worst >= tuned_nominal - 1e-12)
    again = learning_curves(t.result.config, t.frequencies_hz[:5])
    assert np.allclose(again[0], tuned_nominal[:5], rtol=1e-12)


def test_files_and_json(data):
    files = build_report_files(data)
    names = set(files)
    for stem in ("tuning_learning_factor", "tuning_observer_tradeoff", "tuning_ilc_predicted_vs_simulated"):
        assert f"figures/{stem}.png" in names
    md = files["stability_report.md"].decode()
    assert "## The configured design and the tuned design" in md
    assert md.index("## Experiments") < md.index("## The configured design") < md.index("## Provenance")
    doc = json.loads(files["results.json"])
    assert doc["tuned_design"]["tune"]["feasible"] is True
    assert doc["tuned_design"]["tune"]["observer"]["after"]["sigma"] == pytest.approx(
        data.tuning.result.config.observer.sigma
    )


def test_default_report_has_no_tuned_section():
    plain = collect(CONFIG, controllers=("M1",), scenarios=("track1-none",))
    assert plain.tuning is None and tuning_section(plain, {}) is None


def test_worse_runs_are_named_from_the_results(data):
    from mlrt_design.report.sections_tuning import WORSE_FACTOR, _worse_runs

    worse = _worse_runs(data.paper, data.tuning.paper, list(CONTROLLERS))
    expected = {
        (r.controller, r.scenario)
        for r in data.paper.runs
        if data.tuning.paper.get(r.controller, r.scenario).e_rms > WORSE_FACTOR * r.e_rms
    }
    assert {(w["controller"], w["scenario"]) for w in worse} == expected
