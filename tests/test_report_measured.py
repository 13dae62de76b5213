"""The report's "model against measurement" section on a reduced suite.

The full section (the shipped data set, the calibration with every parameter) is in the committed
report and test_report_regenerate; here the section's rendering is checked against the objects it
comes from, with a one-parameter calibration on the Track1 cells of the shipped data set so that it
runs in seconds.
"""

import importlib
import json

import pytest

from mlrt_design import calibration
from mlrt_design.config import Config
from mlrt_design.measured import MeasuredIndices, publication_measurements
from mlrt_design.report import write_report

collect_module = importlib.import_module("mlrt_design.report.collect")
SCENARIOS = ("track1-none", "track1-step")


def _coarse_coupling(config):
    import time

    from mlrt_design.dynamics import coupling_analysis

    t = time.perf_counter()
    return coupling_analysis(config, grid_points=2), time.perf_counter() - t


def _track1_cells() -> MeasuredIndices:
    data = publication_measurements()
    return MeasuredIndices(tuple(c for c in data if c.scenario in SCENARIOS), data.source)


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setattr(collect_module, "_timed_coupling", _coarse_coupling)
    full = calibration.calibrate

    def small(config, measured, **kwargs):
        kwargs.update(parameters=("noise_position",), starts=1, screen=0, executor=None)
        return full(config, measured, **kwargs)

    mp.setattr(calibration, "calibrate", small)
    out = {}
    try:
        for calibrated in (False, True):
            folder = tmp_path_factory.mktemp("calibrated" if calibrated else "default")
            write_report(
                Config(), folder, scenarios=SCENARIOS, measured=_track1_cells(), calibrate=calibrated
            )
            out[calibrated] = (
                (folder / "stability_report.md").read_text(encoding="utf-8"),
                json.loads((folder / "results.json").read_text(encoding="utf-8")),
            )
    finally:
        mp.undo()
    return out


def test_default_model_section_shows_every_cell_with_its_ratio(reports):
    md, results = reports[False]
    assert "## The model against measurement" in md
    cells = results["measurement"]["default"]["residuals"]
    assert len(cells) == len(_track1_cells())
    assert results["measurement"]["calibration"] is None
    for cell in cells:
        # the ratio shown is the one in results.json, to the 3 digits the table gives
        assert f"{cell['ratio']:.3g}" in md
    assert "Run with `--calibrated`" in md


def test_calibrated_section_shows_the_estimate_its_interval_and_predictions(reports):
    md, results = reports[True]
    cal = results["measurement"]["calibration"]
    (estimate,) = cal["parameters"]
    assert estimate["key"] == "simulation.noise.position"
    low, high = estimate["interval_95"]
    assert low <= estimate["value"] <= high
    # shown in µm to 3 digits
    assert f"{estimate['value'] * 1e6:.3g} µm" in md
    predictions = results["measurement"]["calibrated_predictions"]
    assert {p["controller"] for p in predictions} == {"M1", "M2", "M3", "M4"}
    # M2's e_RMS is not in the data set: it is marked as a prediction
    assert "(prediction)" in md
    fitted = [c for c in cal["cells"] if c["used"] == "fitted"]
    assert len(fitted) == len(_track1_cells())


def test_a_log_is_drawn_over_the_simulated_run_of_its_cell(tmp_path):
    from mlrt_design.measured import log_from_result, log_indices
    from mlrt_design.sim import simulate

    config = Config().replace(simulation={"seed": 7, "noise": {"position": 3e-6}})
    log = log_from_result(simulate(config, "M1", "track1-none"), "sensor")
    mp = pytest.MonkeyPatch()
    mp.setattr(collect_module, "_timed_coupling", _coarse_coupling)
    try:
        outcome = write_report(
            Config(),
            tmp_path,
            scenarios=("track1-none",),
            measured=log_indices(log).to_measured(),
            logs=(log,),
        )
    finally:
        mp.undo()
    overlays = [p.name for p in outcome.paths if "measured_overlay" in p.name]
    assert overlays == ["measured_overlay_0_M1_track1-none.png"]
    md = (tmp_path / "stability_report.md").read_text(encoding="utf-8")
    assert "figures/measured_overlay_0_M1_track1-none.png" in md
    # the overlay's simulated trace is the default table's sensor signal of the same run
    (pair,) = outcome.data.measurement.overlays()
    assert pair[0] is log and (pair[1].controller, pair[1].scenario) == ("M1", "track1-none")
