"""Trial logs: indices equal to the simulation's, a known synthetic log, validation, round trips."""

import dataclasses
import json
import math

import numpy as np
import pandas as pd
import pytest

from mlrt_design.config import Config
from mlrt_design.measured import (
    MeasuredDataError,
    compare,
    log_from_frame,
    log_from_result,
    log_indices,
    read_log,
)
from mlrt_design.sim import simulate

CASES = (("M4", "track1-step"), ("M1", "track2-complex"), ("M2", "circle"), ("M3", "track1-polyfoam"))


@pytest.fixture(scope="module")
def runs():
    # 4 track trials (8 s, the step at 5-6 s included) and 3 circle trials: about 1 s for the four runs
    cfg = Config().replace(simulation={"n_trials": 4, "circle_trials": 3})
    return {case: simulate(cfg, *case) for case in CASES}


@pytest.mark.parametrize("case", CASES)
def test_indices_of_a_simulated_log_equal_the_results_own(runs, case):
    result = runs[case]
    got = log_indices(log_from_result(result))
    # the same samples through the same functions (sim.metrics): equal to the last bit
    assert got.e_rms == result.e_rms
    assert got.e_max == result.e_max
    assert got.trial_e_rms == result.trial_e_rms
    assert got.e_max_all == result.e_max_all
    assert got.samples_per_trial == result.samples_per_trial
    assert got.controller == case[0] and got.unit == result.unit


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
@pytest.mark.parametrize("case", CASES[:3])
def test_round_trip_through_a_file_keeps_the_indices(runs, case, suffix, tmp_path):
    log = log_from_result(runs[case])
    path = log.write(tmp_path / f"log{suffix}")
    again = read_log(path)
    assert again.scenario == case[1] and again.controller == case[0]
    np.testing.assert_array_equal(again.time, log.time)
    for axis in log.reference:
        np.testing.assert_array_equal(again.reference[axis], log.reference[axis])
        np.testing.assert_array_equal(again.position[axis], log.position[axis])
    assert log_indices(again) == dataclasses.replace(log_indices(log), source=str(path))


def _synthetic(trials=3, h=1e-3):
    """Track1 log whose error in trial k (1-based) is k µm · sin(2π·5 Hz·t), plus a 300 µm spike at 0.4 s."""
    t = np.arange(trials * 2000) * h
    ref = 3e-3 + 0.5e-3 * np.sin(math.pi * t)
    error = (1 + t // 2.0) * 1e-6 * np.sin(2 * math.pi * 5 * t)
    error[400] = 300e-6
    return pd.DataFrame(
        {"t": t, "ref.z": ref, "pos.z": ref - error, "scenario": "track1-none", "controller": "M1"}
    )


def test_indices_of_a_known_synthetic_log():
    got = log_indices(log_from_frame(_synthetic()))
    # whole periods of a sine sampled uniformly: sample mean of sin² = 1/2 (rounding only);
    # the sine's peak at t = 0.05 s + k/5 s falls on a sample
    assert got.trial_e_rms[1:] == pytest.approx([2e-6 / math.sqrt(2), 3e-6 / math.sqrt(2)], rel=1e-9)
    # trial 1: the spike replaces a zero of the sine (t = 0.4 s): mean e² = (1/2 + 300²/2000) µm²
    assert got.trial_e_rms[0] == pytest.approx(math.sqrt(0.5 + 300**2 / 2000) * 1e-6, rel=1e-9)
    assert got.e_rms == pytest.approx(3e-6 / math.sqrt(2), rel=1e-9)
    assert got.e_max == pytest.approx(3e-6, rel=1e-9)
    assert got.e_max_all == pytest.approx(3e-6, rel=1e-9)  # the spike at 0.4 s is before the window
    assert len(got.trial_e_rms) == 3
    short = log_indices(log_from_frame(_synthetic().iloc[:5000]))  # 2.5 trials: the last complete is trial 2
    assert short.e_rms == pytest.approx(2e-6 / math.sqrt(2), rel=1e-9)
    assert json.loads(json.dumps(got.to_dict()))["trial_e_rms"] == list(got.trial_e_rms)
    assert got.to_pandas()["e_rms"].tolist() == list(got.trial_e_rms)
    assert f"{3e-6 / math.sqrt(2) * 1e6:.4g}" in got._repr_html_()  # µm, last-trial e_RMS
    measured = got.to_measured()
    assert measured.value("M1", "track1-none", "e_rms", 2) == got.trial_e_rms[1]
    assert measured.value("M1", "track1-none", "e_max_all") == got.e_max_all


def _bad(frame, tmp_path, name="log.csv"):
    path = tmp_path / name
    frame.to_csv(path, index=False)
    with pytest.raises(MeasuredDataError) as info:
        read_log(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: ")
    return message


def _set(frame, row, column, value):
    frame = frame.copy()
    frame[column] = frame[column].astype(object)
    frame.loc[row - 1, column] = value
    return frame


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (lambda f: f.drop(columns="pos.z"), "header row, column `pos.z` must be present"),
        (lambda f: f.drop(columns="scenario"), "header row, column `scenario` must be present"),
        (lambda f: _set(f, 10, "pos.z", float("nan")), "row 10, column `pos.z` must be a finite number"),
        (lambda f: _set(f, 11, "ref.z", "n/a"), "row 11, column `ref.z` must be a finite number; got 'n/a'"),
        (lambda f: _set(f, 5, "t", 0.0025), "row 5, column `t` must be strictly increasing"),
        (lambda f: _set(f, 7, "t", 0.0062), "row 7, column `t` must be uniform"),
        (lambda f: _set(f, 3, "scenario", "track3-none"), "row 3, column `scenario` must be one of"),
        (
            lambda f: _set(f, 3, "scenario", "track1-step"),
            "row 3, column `scenario` must be the same in every row",
        ),
        (lambda f: _set(f, 2, "controller", "PID"), "row 2, column `controller` must be one of M1"),
        (lambda f: f.assign(**{"ref.z": f["ref.z"] * 1e3}), "row 1, column `ref.z` must be SI m"),  # in mm
        (lambda f: f.assign(**{"pos.z": f["pos.z"] * 1e3, "ref.z": f["ref.z"] * 1e3}), "column `ref.z`"),
        (
            lambda f: f.assign(**{"pos.z": f["ref.z"] - 0.8e-3}),  # an error beyond the 0.5 mm amplitude
            "row 1, column `pos.z` must be within 500 µm",
        ),
        (lambda f: f.assign(**{"pos.z": f["pos.z"] * 1e6}), "row 1, column `pos.z` must be SI m"),  # in µm
        (lambda f: f.assign(**{"ref.x": 0.0, "pos.x": 2.0}), "row 1, column `pos.x` must be SI m"),
        (
            lambda f: f.assign(**{f"current.{i}": 0.5 for i in range(1, 9)}).pipe(
                _set, 4, "current.3", 1500.0
            ),
            "row 4, column `current.3` must be a current in A",
        ),
        (
            lambda f: f.assign(**{f"current.{i}": 0.5 for i in range(1, 8)}),
            "header row, column `current.8` must be present",
        ),
        (
            lambda f: f.assign(**{"ref.z": f["ref.z"] * 0.1, "pos.z": f["ref.z"] * 0.1}),
            "all rows, column `ref.z` must be a reference of amplitude 500 µm",
        ),
        (lambda f: f.iloc[:1500], "all rows, column `t` must be at least one trial"),
    ],
)
def test_a_bad_log_names_file_row_and_column(tmp_path, change, expected):
    frame = change(_synthetic(trials=1))
    if "at least one trial" in expected:  # a short log reads; its indices are refused
        path = tmp_path / "short.csv"
        frame.to_csv(path, index=False)
        with pytest.raises(MeasuredDataError, match=expected.replace("`", ".")):
            log_indices(read_log(path))
        return
    assert expected in _bad(frame, tmp_path)


def test_labels_given_to_read_log_must_agree(tmp_path):
    frame = _synthetic(trials=1)
    path = tmp_path / "log.csv"
    frame.drop(columns=["scenario", "controller"]).to_csv(path, index=False)
    log = read_log(path, scenario="track1-none", controller="M2")
    assert (log.scenario, log.controller) == ("track1-none", "M2")
    frame.to_csv(path, index=False)
    with pytest.raises(MeasuredDataError, match="row 1, column `scenario` must be the scenario given"):
        read_log(path, scenario="track1-complex")


def test_an_oversized_log_is_refused(tmp_path, monkeypatch):
    path = tmp_path / "log.parquet"
    _synthetic(trials=1).to_parquet(path)
    monkeypatch.setattr("mlrt_design.measured._files.MAX_MEASURED_BYTES", 1000)
    with pytest.raises(MeasuredDataError, match="must be at most"):
        read_log(path)


def test_a_diverged_result_makes_no_log(runs):
    result = dataclasses.replace(runs[CASES[0]], diverged_at=1.0)
    with pytest.raises(MeasuredDataError, match="did not diverge"):
        log_from_result(result)


def test_compare_takes_indices_of_simulated_logs_like_runs(runs):
    run = runs[("M4", "track1-step")]
    measured = log_indices(log_from_result(run)).to_measured()
    through_runs = compare(measured, [run]).to_pandas()
    through_logs = compare(measured, [log_indices(log_from_result(run))]).to_pandas()
    assert through_runs.equals(through_logs)
    assert (through_runs["ratio"] == 1.0).all() and (through_runs["log_ratio"] == 0.0).all()


def test_the_callers_frame_is_left_alone():
    frame = _synthetic(trials=1).rename(columns={"t": " t "})
    log_from_frame(frame)
    assert " t " in frame.columns
