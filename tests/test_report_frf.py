"""`report --frf`: the section with the `check --frf` rows and the figure of the measured and the
model's response in the family's envelope, present only when an FRF is given; results.json gets
the rows. The measurement is synthetic (the model's plant 20 % lighter, one point far outside
the envelope), so what the section must show is known: the reference is `frf_checks` itself.
"""

from __future__ import annotations

import dataclasses
import importlib
import io
import json

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.design._freq import ss_response
from mlrt_design.design.frf import MeasuredFrf
from mlrt_design.design.frf_checks import frf_checks
from mlrt_design.design.loops import loop_parts
from mlrt_design.report.collect import collect
from mlrt_design.report.document import Table
from mlrt_design.report.frf import frf_section
from mlrt_design.report.writer import build_report_files

collect_module = importlib.import_module("mlrt_design.report.collect")


def _frf() -> MeasuredFrf:
    cfg = Config()
    f = np.geomspace(1.0, 200.0, 30)
    g = ss_response(loop_parts(cfg, "z", sampled=True, theta_scale=0.8).plant, 2 * np.pi * f)
    g[20] *= 3.0  # a point the family does not hold
    return MeasuredFrf("z", f, g, std=1e-3 * np.abs(g), source="synthetic.csv", info={"periods_averaged": 32})


@pytest.fixture(scope="module")
def data():
    from mlrt_design.dynamics import coupling_analysis

    coupling = coupling_analysis(Config(), grid_points=2)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(collect_module, "_timed_coupling", lambda _config: (coupling, 0.0))
        return collect(Config(), scenarios=(), frf=_frf())


def test_section_figure_and_results_only_with_an_frf(data, monkeypatch):
    figures_module = importlib.import_module("mlrt_design.report.figures")
    monkeypatch.setattr(figures_module, "png", lambda fig: b"PNG")  # drawn, not rasterised: faster
    expected = frf_checks(Config(), _frf())
    assert [c.name for c in expected.failed] == ["z.frf.family_covers_measurement"]
    sec = frf_section(data, {})
    table = next(b for b in sec.blocks if isinstance(b, Table))
    assert [str(r[0]) for r in table.rows] == [c.name for c in expected.checks]
    assert table.status == tuple(c.passed for c in expected.checks)
    assert not data.passed  # a failing check on the measurement fails the report, as check --frf exits 1

    files = build_report_files(data, generated="now")
    assert "figures/frf_measured.png" in files
    md = files["stability_report.md"].decode()
    assert "The design on the measured frequency response" in md and "frf_measured.png" in md
    results = json.loads(files["results.json"])
    assert [c["name"] for c in results["frf"]["checks"]] == [c.name for c in expected.checks]
    assert results["frf"]["outside_family_hz"] == pytest.approx([float(_frf().frequencies_hz[20])])
    assert results["ok"] is False

    without = dataclasses.replace(data, frf=None)
    assert frf_section(without, {}) is None
    files = build_report_files(without, generated="now")
    assert not any("frf" in name for name in files)
    assert "measured frequency response" not in files["stability_report.md"].decode()
    assert "frf" not in json.loads(files["results.json"])


def test_plotting_takes_arrays_only():
    """The leaf plotting function draws from arrays and a mapping (no domain object)."""
    from mlrt_design.plotting.frf import plot_frf_envelope

    f = np.array([1.0, 10.0, 100.0])
    g = np.array([1.0, 0.1, 0.01]) * np.exp(-0.1j)
    env = {
        "mag_low": np.abs(g) * 0.8,
        "mag_high": np.abs(g) * 1.4,
        "phase_low_deg": -f / 10,
        "phase_high_deg": 0 * f,
    }
    fig = plot_frf_envelope(f, g, g * 1.1, env, radius=0.01 * np.abs(g), outside_hz=[10.0])
    assert len(fig.axes) == 3
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    assert buf.getvalue().startswith(b"\x89PNG")


@pytest.mark.parametrize(
    "text", [None, "frequency_hz,gain\n1,2\n", "# sample_time: 0.002\nfrequency_hz,re,im\n1,1,0\n"]
)
def test_report_frf_bad_file_exits_2_before_any_work(monkeypatch, tmp_path, capsys, text):
    import mlrt_design.report as report
    from mlrt_design.cli import main

    monkeypatch.setattr(report, "write_report", lambda *a, **k: pytest.fail("report started"))
    path = tmp_path / "f.csv"
    if text is not None:
        path.write_text(text)
    argv = ["report", "--frf", str(path), "--out", str(tmp_path / "r"), "--no-calibrated", "--no-tuned"]
    assert main(argv) == 2
    assert "--frf" in capsys.readouterr().err
