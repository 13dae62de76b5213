"""The report's content follows its data: facts in the prose come from the configuration and the
results, numbers stay typed until rendering, and rendering runs nothing.

The coupling analysis (16 s even on a 2-point grid) is computed once for the default
configuration and handed to every `collect` here: it does not depend on the values these tests
change (current limit, trial counts), and no assertion reads it.
"""

import dataclasses
import html
import importlib
import re

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.report import collect
from mlrt_design.report.content import build_document
from mlrt_design.report.document import Flagged, Limit, Quantity, Table, Text, Values
from mlrt_design.report.publication import PUBLICATION_VALUES
from mlrt_design.report.render import to_html, to_markdown

collect_module = importlib.import_module("mlrt_design.report.collect")
CELL_TYPES = (Quantity, Text, Values, Flagged, Limit)


@pytest.fixture(scope="module")
def coupling():
    from mlrt_design.dynamics import coupling_analysis

    return coupling_analysis(Config(), grid_points=2)


@pytest.fixture(scope="module")
def collect_with(coupling):
    def run(config: Config, scenarios=()):
        mp = pytest.MonkeyPatch()
        mp.setattr(collect_module, "_timed_coupling", lambda _config: (coupling, 0.0))
        try:
            return collect(config, scenarios=scenarios)
        finally:
            mp.undo()

    return run


@pytest.fixture(scope="module")
def default_data(collect_with):
    return collect_with(Config())


@pytest.fixture(scope="module")
def changed_data(collect_with):
    return collect_with(Config().replace(actuation={"current_limit": 3.0}, simulation={"n_trials": 6}))


def _markdown(data) -> str:
    return to_markdown(build_document(data, {}, generated="now", config_source="test"))


def _rows(data, first_cell: str) -> list[tuple]:
    """Rows of the document's tables whose first cell reads `first_cell`."""
    doc = build_document(data, {}, generated="now", config_source="test")
    out = []

    def walk(section):
        for block in section.blocks:
            if isinstance(block, Table):
                out.extend(r for r in block.rows if str(r[0]) == first_cell)
        for sub in section.subsections:
            walk(sub)

    for s in doc.sections:
        walk(s)
    return out


def _tables(data) -> list[Table]:
    doc = build_document(data, {}, generated="now", config_source="test")
    tables = []

    def walk(section):
        tables.extend(b for b in section.blocks if isinstance(b, Table))
        for sub in section.subsections:
            walk(sub)

    for s in doc.sections:
        walk(s)
    return tables


def test_last_trial_windows_come_from_the_trial_counts(default_data, changed_data):
    # Track trials are 2 s (config.experiments.TRIAL_PERIODS): 12 trials → 22–24 s, 6 → 10–12 s;
    # the circle (0.4 s trials, circle_trials unchanged at 12) stays 4.4–4.8 s
    before, after = _markdown(default_data), _markdown(changed_data)
    assert "Track1, Track2: 22–24 s" in before and "circle: 4.4–4.8 s" in before
    assert "Track1, Track2: 10–12 s" in after and "circle: 4.4–4.8 s" in after
    assert "22–24 s" not in after


def test_current_limit_in_the_prose_is_the_configured_one(default_data, changed_data):
    before, after = _markdown(default_data), _markdown(changed_data)
    assert "inside ±4 A" in before and "±4 A per phase" in before and "±4 A limit" in before
    assert "inside ±3 A" in after and "±3 A per phase" in after and "±3 A limit" in after
    assert "±4 A" not in after


def test_publication_label_only_while_the_value_is_the_publications(default_data, changed_data):
    (limit_before,) = _rows(default_data, "amplifier limit")
    (limit_after,) = _rows(changed_data, "amplifier limit")
    assert str(limit_before[2]) == "publication"
    assert "publication" != str(limit_after[2])
    assert (
        str(limit_after[2])
        == f"configuration (publication: current_limit = {PUBLICATION_VALUES['actuation.current_limit']:g})"
    )
    (trials_before,) = _rows(default_data, "trials per run")
    (trials_after,) = _rows(changed_data, "trials per run")
    assert str(trials_before[2]) == "publication" and str(trials_after[2]).startswith("configuration")
    # the values the configuration did not change keep their label
    assert str(_rows(changed_data, "observer")[0][2]) == "publication"


def test_numeric_cells_are_typed_and_carry_the_result_objects_values(default_data):
    tables = _tables(default_data)
    assert tables
    for table in tables:
        for row in table.rows:
            assert all(isinstance(c, CELL_TYPES) for c in row), (table.headers, row)
    checks = {c.name: c for c in default_data.checks.checks}
    (rank_row,) = _rows(default_data, "wrench_map.rank")
    assert isinstance(rank_row[1], Quantity) and rank_row[1].value == checks["wrench_map.rank"].value
    assert isinstance(rank_row[2], Limit) and rank_row[2].sense == checks["wrench_map.rank"].sense
    (kind_row,) = _rows(default_data, "ilc.lifted_norm")
    z = list(default_data.checks.axes).index("z")
    cell = kind_row[2 + z]
    assert isinstance(cell, Flagged) and cell.cell.value == checks["z.ilc.lifted_norm"].value
    # the PID gains: a number with its unit, not a string
    gains = [r for r in _rows(default_data, "z") if len(r) == 6]
    assert gains and isinstance(gains[0][2], Quantity)
    assert gains[0][2].value == default_data.checks.axes["z"].pid.gains.kp and gains[0][2].unit == "N/m"


def test_field_model_accuracy_is_the_measured_one(default_data):
    acc = default_data.field_accuracy
    # the fit tolerance is 2e-4 of max|B| per dropped term group (magnetics.field.TOLERANCE);
    # tests/test_magnetics_field.py bounds the RMS error by 2 % in the coil volume
    assert 0.0 < acc.rms_relative < 0.02 and acc.rms_relative <= acc.max_relative
    text = _markdown(default_data)
    assert f"{Quantity(100 * acc.rms_relative, '%', 2)} relative RMS" in text
    # the generated prose (the embedded TOML, written by config/, left out) cites no internal spec
    prose = re.sub(r"```.*?```", "", text, flags=re.S)
    assert "≈1e-4" not in prose and "BRIEF" not in prose


def test_exact_ring_field_is_magpylibs_ring_and_a_cached_copy_of_it(tmp_path, monkeypatch):
    """The accuracy's reference field: Magpylib's CylinderSegment per segment, summed (the field
    is additive), computed on a cold cache and read back, unchanged, on a warm one."""
    import magpylib

    from mlrt_design.magnetics import magnet_segments
    from mlrt_design.report.accuracy import exact_ring_field

    monkeypatch.setenv("MLRT_DESIGN_CACHE", str(tmp_path))
    config = Config()
    points = np.array([[0.06, 0.0, -0.002], [0.0, 0.07, -0.004], [-0.05, -0.02, -0.003]])
    direct = sum(
        magpylib.magnet.CylinderSegment(
            polarization=s.polarization,
            dimension=(s.r_inner, s.r_outer, s.height, np.degrees(s.phi_start), np.degrees(s.phi_end)),
            position=(0.0, 0.0, s.z_bottom + 0.5 * s.height),
        ).getB(points)
        for s in magnet_segments(config)
    )
    cold = exact_ring_field(config, points)
    assert len(list(tmp_path.glob("exact_ring_field_*.npy"))) == 1
    # a sum in another order: the same field to rounding (max |B| is ~0.5 T)
    assert np.max(np.abs(cold - direct)) < 1e-12
    assert np.array_equal(exact_ring_field(config, points), cold)
    # another point set is another entry
    exact_ring_field(config, points[:2])
    assert len(list(tmp_path.glob("exact_ring_field_*.npy"))) == 2


def test_rendering_runs_no_design_analysis_or_simulation(collect_with, monkeypatch, tmp_path):
    """Build every file of the report from collected data with every computing entry point gone."""
    import mlrt_design.design
    import mlrt_design.dynamics
    import mlrt_design.magnetics
    import mlrt_design.report.accuracy
    import mlrt_design.report.convergence
    import mlrt_design.sim
    import mlrt_design.sim.runner
    from mlrt_design.report.writer import build_report_files
    from mlrt_design.sim.results import PaperResult

    data = collect_with(
        Config().replace(simulation={"n_trials": 2, "circle_trials": 2}),
        scenarios=("track1-none", "track1-step"),
    )

    def gone(*args, **kwargs):
        raise AssertionError("the report computed while rendering")

    for module, names in (
        (mlrt_design.sim, ("simulate", "run_paper")),
        (mlrt_design.sim.runner, ("simulate", "run_paper")),
        (mlrt_design.design, ("run_checks", "design_axis", "ilc_error_ratio")),
        (mlrt_design.dynamics, ("coupling_analysis",)),
        (mlrt_design.magnetics, ("turn_sweep", "force_constants", "gamma_conditioning")),
        (mlrt_design.report.accuracy, ("field_accuracy",)),
        (mlrt_design.report.convergence, ("convergence_comparisons", "lag_floor", "measurement_lag")),
        (collect_module, ("collect",)),
    ):
        for name in names:
            if hasattr(module, name):
                monkeypatch.setattr(module, name, gone)
    monkeypatch.setattr(PaperResult, "step_table", gone)
    files = build_report_files(data, generated="now")
    page = files["stability_report.html"].decode()
    text = html.unescape(re.sub(r"<[^>]+>", " ", page))
    assert "Step rejection" in text and "Predicted and simulated convergence" in text
    m1 = data.paper.get("M1", "track1-none")
    assert f"{m1.e_rms * 1e6:.3f}" in text
    assert set(files) >= {"stability_report.html", "stability_report.md", "results.json"}


def test_markdown_and_html_come_from_the_same_view_models(default_data):
    doc = build_document(default_data, {}, generated="now", config_source="test")
    page = html.unescape(re.sub(r"<[^>]+>", " ", to_html(doc)))
    md = to_markdown(doc)
    for table in _tables(default_data):
        for row in table.rows[:3]:
            for cell in row:
                assert str(cell) in page
                assert str(cell).replace("|", "\\|") in md


def test_data_replaced_is_data_shown(default_data):
    """A value changed in the collected data (not in the configuration) changes the text: the
    sections read the data, they do not recompute it."""
    acc = dataclasses.replace(default_data.field_accuracy, rms_relative=0.123)
    text = _markdown(dataclasses.replace(default_data, field_accuracy=acc))
    assert "12 % relative RMS" in text
