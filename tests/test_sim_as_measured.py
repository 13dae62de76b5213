"""One way to ask what the table would measure: `simulate(..., as_measured=True)` and `--as-measured`.

The calibration reproduces a data set with the data set's controller assumptions and indices of the
sensor signal (`calibration.simulate_cells`); a run asked for "as measured" must give the very same
numbers, so that a user running the calibrated configuration reproduces the calibration's cells.
"""

import json

import numpy as np
import pytest

from mlrt_design.calibration.problem import simulate_cells
from mlrt_design.cli import main
from mlrt_design.config import Config
from mlrt_design.sim import run_paper, simulate


@pytest.fixture(scope="module")
def dataset_table() -> Config:
    """A short run (4 trials) whose data set's controller filtered D̂ at 40 Hz, with 5 µm noise."""
    return Config().replace(
        simulation={"n_trials": 4, "circle_trials": 3, "noise": {"position": 5e-6}},
        dataset={"observer_lowpass_hz": 40.0},
    )


@pytest.mark.parametrize(("controller", "scenario"), [("M2", "track1-step"), ("M1", "circle")])
def test_as_measured_reproduces_the_calibrations_cells(dataset_table, controller, scenario):
    run = simulate(dataset_table, controller, scenario, as_measured=True)
    cell = simulate_cells(dataset_table, ((controller, scenario),))[(controller, scenario)]
    # the same runs reduced by two codes (the runner's indices and measured.log_indices of the log):
    # equal up to the order of floating-point sums
    np.testing.assert_allclose(run.e_rms, cell.e_rms, rtol=1e-12)
    np.testing.assert_allclose(run.e_max, cell.e_max, rtol=1e-12)
    np.testing.assert_allclose(run.trial_e_rms, cell.trial_e_rms, rtol=1e-12)
    if cell.e_max_all is not None:
        np.testing.assert_allclose(run.e_max_all, cell.e_max_all, rtol=1e-12)
    assert run.index_signal == "sensor" and "[dataset] applied" in run.basis and "40 Hz" in run.basis


def test_without_the_switch_the_configured_controller_and_true_position(dataset_table):
    plain = simulate(dataset_table, "M2", "track1-step")
    measured = simulate(dataset_table, "M2", "track1-step", as_measured=True)
    assert plain.index_signal == "position" and "were not applied" in plain.basis
    # without the switch [dataset] is ignored: the same run as with no data-set assumptions at all
    ignored = simulate(dataset_table.replace(dataset={"observer_lowpass_hz": 0.0}), "M2", "track1-step")
    assert plain.e_rms == ignored.e_rms and plain.trial_e_rms == ignored.trial_e_rms
    # the sensor signal carries the 5 µm noise on top of what the loop lets through to the position
    assert measured.e_rms > plain.e_rms
    assert plain.to_dict()["dataset_applied"] is False and measured.to_dict()["dataset_applied"] is True


def test_paper_labels_its_tables(dataset_table):
    paper = run_paper(dataset_table, controllers=("M1",), scenarios=("track1-none",), as_measured=True)
    assert "[dataset] applied" in paper.to_markdown()
    assert paper.runs[0].index_signal == "sensor"
    plain = run_paper(dataset_table, controllers=("M1",), scenarios=("track1-none",))
    assert "were not applied" in plain.to_markdown()


def test_cli_simulate_as_measured(dataset_table, tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text(dataset_table.to_toml())
    assert (
        main(
            [
                "simulate",
                "--config",
                str(path),
                "--controller",
                "M1",
                "--scenario",
                "track1-none",
                "--as-measured",
                "--json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["index_signal"] == "sensor" and out["dataset_applied"] is True
    assert main(["simulate", "--config", str(path), "--controller", "M1", "--scenario", "track1-none"]) == 0
    assert "[dataset] assumptions were not applied" in capsys.readouterr().out


def test_bad_index_signal_is_named():
    from mlrt_design.errors import MlrtInputError
    from mlrt_design.sim import build_plan, run_plan

    plan = build_plan(Config().replace(simulation={"n_trials": 1}), "M1", "track1-none")
    with pytest.raises(MlrtInputError, match="index_signal"):
        run_plan(plan, index_signal="truth")
