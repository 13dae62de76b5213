"""The step-rejection table of `PaperResult`: layout, units, and the observer's physics."""

import dataclasses

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.sim import build_plan, run_paper, run_plan
from mlrt_design.sim.results import _settle_time
from mlrt_design.sim.scenarios import STEP_TABLE_TITLE


@pytest.fixture(scope="module")
def paper():
    # 4 trials (8 s) cover the step (5–6 s) and 2 s after its removal; ~0.5 s for the 8 runs
    cfg = Config().replace(simulation={"n_trials": 4})
    step = cfg.simulation.step
    result = run_paper(cfg, scenarios=("track1-none", "track1-step"))
    return dataclasses.replace(result, step_interval=(step.start, step.end))


def test_settle_time_on_a_known_signal():
    # |e| = 1 on [0, 0.3) s, then 0.1: below the threshold 0.5 from t = 0.3 s on
    h = 1e-3
    t = np.arange(0, 1.0, h)
    e = np.where(t < 0.3 - h / 2, 1.0, 0.1)
    assert _settle_time(e, t, 0.0, 1.0, 0.5, h) == pytest.approx(0.3, abs=h / 2)
    assert _settle_time(0.1 * e, t, 0.0, 1.0, 0.5, h) == 0.0  # never above
    assert _settle_time(np.ones_like(t), t, 0.0, 1.0, 0.5, h) is None  # above at the window's end


def test_step_table_layout_and_units(paper):
    assert "step" not in paper.table_keys()  # no convergence figure for it
    header, rows = paper.step_table()
    assert header == [
        "controller",
        "track1-step e_max_all [µm]",
        "track1-step recovery after onset [s]",
        "track1-step recovery after removal [s]",
    ]
    assert [r[0] for r in rows] == ["M1", "M2", "M3", "M4"]
    run = paper.get("M1", "track1-step")
    assert float(rows[0][1]) == pytest.approx(run.e_max_all * 1e6, abs=1e-3)  # µm, 3 decimals
    for row in rows:
        assert 0.0 <= float(row[2]) < 1.0  # every controller settles while the 1 s step acts
    assert STEP_TABLE_TITLE in paper.to_markdown()
    assert paper.to_csv("step").splitlines()[0] == ",".join(header)
    # without a known step interval only e_max_all is shown
    bare = dataclasses.replace(paper, step_interval=None)
    assert bare.step_table()[0] == ["controller", "track1-step e_max_all [µm]"]


def test_observer_rejects_the_step(paper):
    # physics, not numbers: the disturbance observer (M2, M4) keeps the step's peak error and the
    # recovery time below those of the same loop without it (M1, M3)
    rows = {r[0]: r for r in paper.step_table()[1]}
    assert float(rows["M2"][1]) < float(rows["M1"][1])
    assert float(rows["M4"][1]) < float(rows["M3"][1])
    assert float(rows["M2"][2]) < float(rows["M1"][2])


def test_results_show_themselves_and_convert_to_pandas(paper):
    """`_repr_html_` shows the numbers in display units; `to_pandas` holds the same numbers (SI)."""
    run = paper.get("M2", "track1-step")
    page = run._repr_html_()
    assert "<table>" in page and "e_RMS, last trial [µm]" in page
    assert f"{run.e_rms * 1e6:.4g}" in page
    frame = run.to_pandas()
    assert list(frame.columns) == ["time", "reference", "position", "measured", "u_applied", "error"]
    assert len(frame) == run.time.size
    assert np.sqrt(np.mean(frame["error"].to_numpy()[-run.samples_per_trial :] ** 2)) == pytest.approx(
        run.e_rms, rel=1e-12
    )
    table = paper.to_pandas()
    assert len(table) == len(paper.runs) == 8
    row = table[(table.controller == "M2") & (table.scenario == "track1-step")].iloc[0]
    assert row.e_rms == run.e_rms and row.trials == 4 and not row.diverged
    suite = paper._repr_html_()
    assert suite.count("<table>") == 2  # the Track1 table and the step-rejection table
    assert paper.table("track1")[1][1][1] in suite  # M2's e_RMS cell as in the Markdown table


def test_circle_series_have_x_and_y_columns():
    cfg = Config().replace(simulation={"circle_trials": 2})
    frame = run_plan(build_plan(cfg, "M1", "circle")).to_pandas()
    assert {"reference_x", "reference_y", "position_x", "position_y", "error"} <= set(frame.columns)
    assert np.hypot(frame.reference_x, frame.reference_y).to_numpy() == pytest.approx(0.6e-3, rel=1e-12)
