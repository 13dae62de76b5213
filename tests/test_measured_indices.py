"""Measured indices: the shipped data set, the file format's validation, round trips, `compare`."""

import dataclasses
import importlib.resources
import json
import math

import numpy as np
import pandas as pd
import pytest

from mlrt_design.config import Config
from mlrt_design.errors import MlrtInputError
from mlrt_design.measured import (
    INDEX_NAMES,
    MeasuredDataError,
    compare,
    publication_measurements,
    read_indices,
)
from mlrt_design.sim import CONTROLLER_NAMES, SCENARIO_NAMES, simulate

# The publication's M1 table entries (Sensors 22 (2022) 4270, Tables 1-4, last trial) in µm / mrad
# and the step peaks of its Sect. 4.3.1, typed in independently of the CSV: the file must hold
# exactly these, converted to SI (tolerance: decimal-to-binary rounding only).
PUBLISHED = {
    ("M1", "track1-none", "e_rms"): 3.083e-6,
    ("M1", "track1-none", "e_max"): 6.996e-6,
    ("M1", "track2-none", "e_rms"): 2.159e-3,
    ("M1", "track2-none", "e_max"): 4.999e-3,
    ("M1", "track1-complex", "e_rms"): 34.058e-6,
    ("M1", "track1-complex", "e_max"): 59.915e-6,
    ("M1", "track2-complex", "e_rms"): 2.918e-3,
    ("M1", "track2-complex", "e_max"): 5.418e-3,
    ("M1", "track1-polyfoam", "e_rms"): 52.034e-6,
    ("M1", "track1-polyfoam", "e_max"): 97.302e-6,
    ("M1", "circle", "e_rms"): 59.869e-6,
    ("M1", "circle", "e_max"): 96.935e-6,
    ("M1", "track1-step", "e_max_all"): 85e-6,
    ("M3", "track1-step", "e_max_all"): 85e-6,
    ("M2", "track1-step", "e_max_all"): 21e-6,
    ("M4", "track1-step", "e_max_all"): 21e-6,
    ("M1", "track2-step", "e_max_all"): 22e-3,
    ("M3", "track2-step", "e_max_all"): 22e-3,
    ("M2", "track2-step", "e_max_all"): 6e-3,
    ("M4", "track2-step", "e_max_all"): 6e-3,
}

HEADER = "controller,scenario,index,value,trial,uncertainty\n"
GOOD_ROWS = [
    "M1,track1-none,e_rms,3.083e-06,,",
    "M1,track1-none,e_max,6.996e-06,,",
    "M2,track1-step,e_max_all,2.1e-05,,",
]


def test_shipped_file_is_package_data_and_every_row_a_known_cell():
    path = importlib.resources.files("mlrt_design.data") / "publication_measurements.csv"
    assert path.is_file()
    data = publication_measurements()
    assert len(data) == len(PUBLISHED)
    for row in data:
        assert row.controller in CONTROLLER_NAMES
        assert row.scenario in SCENARIO_NAMES
        assert row.index in INDEX_NAMES
        assert row.trial is None
        assert row.unit == ("rad" if row.scenario.startswith("track2") else "m")
        assert "Sensors 22 (2022) 4270" in row.source
        assert math.isclose(row.value, PUBLISHED[(row.controller, row.scenario, row.index)], rel_tol=1e-12)


def test_shipped_file_marks_the_texts_about_values_and_their_uncertainty():
    data = publication_measurements()
    for row in data:
        if row.index == "e_max_all":  # "about 85 µm": ±1 in the last digit given
            assert "approximate" in row.note and "Sect. 4.3.1" in row.source
            assert row.uncertainty == (1e-3 if row.unit == "rad" else 1e-6)
        else:  # table entries given to 0.001 µm or mrad: half the rounding step
            assert row.controller == "M1" and "Tables 1-4" in row.source
            assert row.uncertainty == (5e-7 if row.unit == "rad" else 5e-10)
    assert any("Sensors 22 (2022) 4270" in c for c in data.comments)


def test_lookup_per_cell():
    data = publication_measurements()
    assert data.value("M1", "circle", "e_max") == 96.935e-6
    assert data.get("M4", "track2-step", "e_max_all").value == 6e-3
    with pytest.raises(KeyError):
        data.get("M2", "track1-none", "e_rms")  # not in the publication's rows we ship
    assert ("M1", "track1-none") in data.cells


def _write(tmp_path, rows, header=HEADER, name="indices.csv"):
    path = tmp_path / name
    path.write_text("# a comment line\n" + header + "\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize(
    ("row", "column", "text"),
    [
        ("M5,track1-none,e_rms,3e-06,,", "controller", "one of M1"),
        ("M1,track3-none,e_rms,3e-06,,", "scenario", "one of track1-none"),
        ("M1,track1-none,e_mean,3e-06,,", "index", "one of e_rms"),
        ("M1,track1-none,e_rms,nan,,", "value", "got 'nan'"),
        ("M1,track1-none,e_rms,,,", "value", "a finite number"),
        ("M1,track1-none,e_rms,abc,,", "value", "got 'abc'"),
        ("M1,track1-none,e_rms,3.083,,", "value", "unit slip"),  # µm written where m is required
        ("M1,track2-none,e_rms,2.159,,", "value", "unit slip"),  # mrad written where rad is required
        ("M1,track1-none,e_rms,-3e-06,,", "value", "in [0, 0.0005]"),
        ("M1,track1-none,e_rms,3e-06,0,", "trial", "trial number >= 1"),
        ("M1,track1-none,e_rms,3e-06,1.5,", "trial", "trial number >= 1"),
        ("M1,track1-step,e_max_all,3e-06,2,", "trial", "empty for e_max_all"),
        ("M1,track1-none,e_rms,3e-06,,-1e-7", "uncertainty", "empty or in [0"),
        ("M1,track1-none,e_rms,4e-06,,", "index", "also in row 1"),  # duplicate of row 1
    ],
)
def test_a_bad_cell_names_file_row_and_column(tmp_path, row, column, text):
    path = _write(tmp_path, [*GOOD_ROWS, row])
    with pytest.raises(MeasuredDataError) as info:
        read_indices(path)
    message = str(info.value)
    assert isinstance(info.value, MlrtInputError)
    assert "\n" not in message
    assert message.startswith(f"{path}: row {len(GOOD_ROWS) + 1}, column `{column}` must be ")
    assert text in message


def test_a_missing_column_names_file_header_and_column(tmp_path):
    path = _write(
        tmp_path, ["M1,track1-none,e_rms,,"], header="controller,scenario,index,trial,uncertainty\n"
    )
    with pytest.raises(MeasuredDataError, match=r"indices\.csv: header row, column `value` must be present"):
        read_indices(path)


def test_missing_empty_and_oversized_files(tmp_path, monkeypatch):
    with pytest.raises(MeasuredDataError, match="must be an existing file"):
        read_indices(tmp_path / "absent.csv")
    with pytest.raises(MeasuredDataError, match="header line and data rows"):
        read_indices(_write(tmp_path, [], header=""))
    path = _write(tmp_path, GOOD_ROWS)
    monkeypatch.setattr("mlrt_design.measured._files.MAX_MEASURED_BYTES", 2**20 // 10_000)
    with pytest.raises(MeasuredDataError, match=r"must be at most 0 MiB .*MAX_MEASURED_BYTES"):
        read_indices(path)


def test_round_trip_csv_and_parquet(tmp_path):
    data = publication_measurements()
    csv_path = tmp_path / "copy.csv"
    csv_path.write_text(data.to_csv())
    again = read_indices(csv_path)
    assert again.rows == data.rows and again.comments == data.comments
    parquet_path = tmp_path / "copy.parquet"
    data.to_pandas().to_parquet(parquet_path, index=False)
    assert read_indices(parquet_path).rows == data.rows
    trial = _write(tmp_path, [*GOOD_ROWS, "M1,track1-none,e_rms,2e-06,3,"], name="trial.csv")
    assert read_indices(trial).get("M1", "track1-none", "e_rms", 3).value == 2e-6


def test_to_dict_is_json_safe():
    data = publication_measurements()
    rows = json.loads(json.dumps(data.to_dict(), allow_nan=False))["rows"]
    assert rows[0] == {
        **rows[0],
        "controller": "M1",
        "scenario": "track1-none",
        "value": 3.083e-6,
        "trial": None,
    }


def test_repr_html_shows_display_units():
    text = publication_measurements()._repr_html_()
    assert "3.083 µm" in text and "2.159 mrad" in text and "approximate" in text


@pytest.fixture(scope="module")
def short_runs():
    # 4 trials (8 s) cover the step (5-6 s); about 0.5 s for the three runs
    cfg = Config().replace(simulation={"n_trials": 4})
    return [
        simulate(cfg, c, s) for c, s in (("M1", "track1-none"), ("M1", "track1-step"), ("M2", "track1-step"))
    ]


def test_compare_ratio_and_log_ratio_per_cell(short_runs):
    data = publication_measurements()
    comparison = compare(data, short_runs)
    assert len(comparison) == len(data)
    run = short_runs[0]
    cell = comparison.get("M1", "track1-none", "e_rms")
    assert cell.status == "ok" and cell.simulated == run.e_rms
    assert cell.ratio == run.e_rms / 3.083e-6
    assert cell.log_ratio == math.log(run.e_rms / 3.083e-6)
    step = comparison.get("M2", "track1-step", "e_max_all")
    assert step.simulated == short_runs[2].e_max_all
    assert comparison.get("M1", "circle", "e_rms").status == "not simulated"
    assert comparison.get("M1", "circle", "e_rms").ratio is None
    assert len(comparison.log_ratios) == 4  # track1-none e_rms, e_max; M1 and M2 track1-step
    frame = comparison.to_pandas()
    assert isinstance(frame, pd.DataFrame) and len(frame) == len(data)
    assert frame["status"].eq("ok").sum() == 4
    assert "simulated / measured" in comparison._repr_html_()
    markdown = comparison.to_markdown().splitlines()
    assert len(markdown) == 2 + len(data)
    assert markdown[2].startswith("| M1 | track1-none | e_rms | 3.083 µm | ")
    assert f"| {run.e_rms / 3.083e-6:.3g} |" in markdown[2]
    assert "not simulated" in comparison.to_markdown()
    as_json = json.loads(json.dumps(comparison.to_dict(), allow_nan=False))
    assert as_json["residuals"][0]["ratio"] == cell.ratio
    fig = comparison.plot()
    points = fig.axes[0].get_lines()[-1]
    np.testing.assert_array_equal(points.get_xdata(), [r for r in frame["ratio"] if r == r])


def test_compare_marks_a_diverged_run_and_a_missing_trial(short_runs, tmp_path):
    run = dataclasses.replace(short_runs[0], diverged_at=1.0, e_rms=None, e_max=None)
    comparison = compare(publication_measurements(), [run])
    assert comparison.get("M1", "track1-none", "e_rms").status == "diverged"
    path = _write(tmp_path, ["M1,track1-none,e_rms,2e-06,2,", "M1,track1-none,e_rms,2e-06,9,"])
    per_trial = compare(read_indices(path), short_runs)
    assert per_trial.get("M1", "track1-none", "e_rms", 2).simulated == short_runs[0].trial_e_rms[1]
    assert per_trial.get("M1", "track1-none", "e_rms", 9).status == "no value"  # 4 trials simulated
