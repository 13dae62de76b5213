"""The report's Deployment section (``write_report(..., deployment=True)``, ``report --deployment``).

A real short deployment is collected once (one export of the default configuration, timed over a
few thousand samples; M4 on the circle, two trials, in double and single precision against the
simulation); the section must show its numbers, the report its histogram and results.json its
`deployment` key, and without the flag none of them. An unsupported learning law is refused
before anything runs (exit 2 from the CLI).
"""

from __future__ import annotations

import dataclasses
import html
import importlib
import json
import re
import shutil

import pytest

from mlrt_design.cli import main
from mlrt_design.config import Config
from mlrt_design.export import ExportUnsupported
from mlrt_design.report.content import build_document
from mlrt_design.report.deployment import collect_deployment
from mlrt_design.report.document import Quantity
from mlrt_design.report.render import to_markdown
from mlrt_design.report.results import results_dict
from mlrt_design.report.sections_deployment import _us

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs the system C compiler")
collect_module = importlib.import_module("mlrt_design.report.collect")
TITLE = "Deployment: the exported C controller"


@pytest.fixture(scope="module")
def deployed():
    return collect_deployment(Config(), samples=3000, warmup=300)


@pytest.fixture(scope="module")
def collected(deployed):
    """collect(..., deployment=True) of one experiment, the coupling analysis and the deployment
    replaced by the fixtures' (their own cost is not what is tested here)."""
    from mlrt_design.dynamics import coupling_analysis

    coupling = coupling_analysis(Config(), grid_points=2)
    asked = []
    mp = pytest.MonkeyPatch()
    mp.setattr(collect_module, "_timed_coupling", lambda _config: (coupling, 0.0))
    mp.setattr(
        "mlrt_design.report.deployment.collect_deployment", lambda config: asked.append(config) or deployed
    )
    try:
        data = collect_module.collect(
            Config().replace(simulation={"n_trials": 2, "circle_trials": 2}),
            scenarios=("track1-none",),
            deployment=True,
        )
    finally:
        mp.undo()
    assert len(asked) == 1
    return data


def test_the_deployment_figures_are_measured(deployed):
    eq, t = deployed.equivalence, deployed.timing.summary()
    assert eq["position_rel"] < 1e-9 and eq["u_applied_rel"] < 1e-9
    assert f"{eq['e_rms']['exported']:.6g}" == f"{eq['e_rms']['simulated']:.6g}"
    assert 0 < eq["single_position_m"] < eq["sensor_noise_m"]
    assert eq["single_currents_A"] > 0  # float rounding is there, and small
    assert t["samples"] == 3000 and t["boundary_us"]["n"] == 1  # 3300 samples: one boundary after the warm-up
    assert 0 < t["step_us"]["median"] <= t["step_us"]["p99.9"] <= t["step_us"]["worst"]
    assert t["step_not_preempted_us"]["n"] + t["preempted_samples"] == 3000
    assert deployed.library_bytes["text"] > 48 * 672 * 8  # the surrogate's coefficients are in it
    assert deployed.export["learning_law"] == "pd"


def test_the_section_appears_with_its_figures_when_asked(collected, deployed):
    from mlrt_design.report.writer import build_report_files

    assert collected.deployment is deployed
    files = build_report_files(collected, generated="now")
    assert "figures/deployment_timing.png" in files
    text = html.unescape(re.sub(r"<[^>]+>", " ", files["stability_report.html"].decode()))
    assert TITLE in text
    md = files["stability_report.md"].decode()
    assert "figures/deployment_timing.png" in md
    t = deployed.timing.summary()
    assert str(_us(t["step_us"]["p99.9"])) in md and str(_us(t["step_not_preempted_us"]["p99.9"])) in md
    assert str(Quantity(deployed.equivalence["position_rel"], digits=2)) in md
    assert str(Quantity(deployed.library_bytes["text"], "B", 6)) in md
    results = json.loads(files["results.json"])
    assert results["deployment"]["timing"]["step_us"] == pytest.approx(t["step_us"])
    assert results["deployment"]["equivalence"]["run"] == "M4 circle"
    assert results["deployment"]["library_bytes"] == deployed.library_bytes


def test_the_section_is_absent_otherwise(collected):
    data = dataclasses.replace(collected, deployment=None)
    doc = build_document(data, {}, generated="now", config_source="test")
    assert TITLE not in to_markdown(doc)
    assert "deployment" not in results_dict(data, generated="now", files=[])


def test_an_unsupported_law_is_refused_before_anything_runs(monkeypatch, tmp_path):
    c = Config()
    c = dataclasses.replace(c, ilc=dataclasses.replace(c.ilc, law="constrained"))

    def ran(*args, **kwargs):
        raise AssertionError("ran before refusing the law")

    monkeypatch.setattr("mlrt_design.design.run_checks", ran)
    with pytest.raises(ExportUnsupported, match="constrained"):
        collect_module.collect(c, scenarios=(), deployment=True)
    cfg = tmp_path / "c.toml"
    cfg.write_text('[ilc]\nlaw = "constrained"\n')
    argv = ["report", "--config", str(cfg), "--deployment", "--measured", "none", "--no-tuned"]
    assert main([*argv, "--out", str(tmp_path / "r")]) == 2
    assert not list((tmp_path / "r").glob("*"))  # nothing written
