"""The report's "model against measurement" section on a reduced suite.

The full section (the shipped data set, the calibration with every parameter) is in the committed
report and test_report_regenerate; here the section's rendering is checked against the objects it
comes from, on one report: the Track1 cells of the shipped data set plus a trial log, with a
one-parameter calibration so that it runs in seconds.
"""

import importlib
import json

import pytest

from mlrt_design import calibration
from mlrt_design.config import Config
from mlrt_design.measured import MeasuredIndices, log_from_result, log_indices, publication_measurements
from mlrt_design.report import write_report
from mlrt_design.sim import simulate

collect_module = importlib.import_module("mlrt_design.report.collect")
SCENARIOS = ("track1-none", "track1-step")


def _coarse_coupling(config):
    import time

    from mlrt_design.dynamics import coupling_analysis

    t = time.perf_counter()
    return coupling_analysis(config, grid_points=2), time.perf_counter() - t


def _track1_step_cells() -> MeasuredIndices:
    data = publication_measurements()
    return MeasuredIndices(tuple(c for c in data if c.scenario == "track1-step"), data.source)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """One report: the step cells of the shipped data set and, as a log, M1 on track1-none simulated
    with 3 µm of sensor noise on another seed (logged from the sensor signal)."""
    config = Config().replace(simulation={"seed": 7, "noise": {"position": 3e-6}})
    log = log_from_result(simulate(config, "M1", "track1-none"), "sensor")
    measured = _track1_step_cells().combined(log_indices(log).to_measured())
    mp = pytest.MonkeyPatch()
    mp.setattr(collect_module, "_timed_coupling", _coarse_coupling)
    full = calibration.calibrate

    def small(config, measured, **kwargs):
        kwargs.update(parameters=("noise_position",), starts=1, screen=0, executor=None)
        return full(config, measured, **kwargs)

    mp.setattr(calibration, "calibrate", small)
    folder = tmp_path_factory.mktemp("report")
    try:
        outcome = write_report(
            Config(), folder, scenarios=SCENARIOS, measured=measured, logs=(log,), calibrate=True
        )
    finally:
        mp.undo()
    md = (folder / "stability_report.md").read_text(encoding="utf-8")
    results = json.loads((folder / "results.json").read_text(encoding="utf-8"))
    return outcome, md, results, measured, log


def test_every_cell_is_shown_with_its_default_and_calibrated_ratio(report):
    _, md, results, measured, _ = report
    assert "## The model against measurement" in md
    default = results["measurement"]["default"]["residuals"]
    cells = results["measurement"]["calibration"]["cells"]
    assert len(default) == len(cells) == len(measured)
    for before, after in zip(default, cells, strict=True):
        assert before["ratio"] == pytest.approx(after["ratio_default"], rel=1e-12)
        # the ratios shown are the ones in results.json, to the 3 digits the table gives
        assert f"{after['ratio_default']:.3g}" in md and f"{after['ratio_calibrated']:.3g}" in md


def test_the_estimate_its_interval_and_the_predictions_are_shown(report):
    _, md, results, _, _ = report
    (estimate,) = results["measurement"]["calibration"]["parameters"]
    assert estimate["key"] == "simulation.noise.position"
    low, high = estimate["interval_95"]
    assert low <= estimate["value"] <= high
    assert f"{estimate['value'] * 1e6:.3g} µm" in md  # shown in µm to 3 digits
    predictions = results["measurement"]["calibrated_predictions"]
    assert {p["controller"] for p in predictions} == {"M1", "M2", "M3", "M4"}
    # M2's e_RMS on track1-none is in neither the data set nor the log: marked as a prediction
    assert "(prediction)" in md


def test_the_log_is_drawn_over_the_calibrated_run_of_its_cell(report):
    outcome, md, _, _, log = report
    overlays = [p.name for p in outcome.paths if "measured_overlay" in p.name]
    assert overlays == ["measured_overlay_0_M1_track1-none.png"]
    assert "figures/measured_overlay_0_M1_track1-none.png" in md
    (pair,) = outcome.data.measurement.overlays()
    assert pair[0] is log and (pair[1].controller, pair[1].scenario) == ("M1", "track1-none")
    # the simulated trace is the calibrated table's sensor signal: its e_RMS is the prediction's
    predicted = outcome.data.measurement.predicted[("M1", "track1-none")]
    assert log_indices(pair[1]).e_rms == pytest.approx(predicted.e_rms, rel=1e-12)
