"""Overlay figures of measured against simulated runs (plotting/measured.py)."""

import numpy as np
import pytest
from matplotlib.figure import Figure

from mlrt_design.config import Config
from mlrt_design.measured import log_from_result
from mlrt_design.plotting.measured import plot_overlay, plot_trial_rms
from mlrt_design.sim import simulate


@pytest.fixture(scope="module")
def pair():
    cfg = Config().replace(simulation={"n_trials": 3})
    return simulate(cfg, "M1", "track1-complex"), simulate(cfg, "M3", "track1-complex")


def test_overlay_draws_both_errors_and_trial_rms_in_display_units(pair):
    measured, simulated = pair
    fig = log_from_result(measured).plot(simulated)
    assert isinstance(fig, Figure)
    traces, trials = fig.axes
    assert [line.get_label() for line in traces.get_lines()] == ["measured M1", "simulated M3"]
    assert "[µm]" in traces.get_ylabel() and trials.get_yscale() == "log"
    # the right panel's points are the per-trial e_RMS in µm, measured first
    for line, run in zip(trials.get_lines(), pair, strict=True):
        np.testing.assert_allclose(line.get_ydata(), np.asarray(run.trial_e_rms) * 1e6, rtol=1e-12)
        np.testing.assert_array_equal(line.get_xdata(), np.arange(1, 4))


def test_single_log_figures():
    cfg = Config().replace(simulation={"n_trials": 2})
    log = log_from_result(simulate(cfg, "M2", "track2-none"))
    fig = plot_trial_rms(log)
    assert len(fig.axes[0].get_lines()) == 1 and "[mrad]" in fig.axes[0].get_ylabel()
    assert len(plot_overlay(log).axes) == 2
