"""The report's options: one validated object from the command line or a script to `collect`."""

import pytest

from mlrt_design.errors import MlrtInputError
from mlrt_design.report import ReportOptions
from mlrt_design.report.options import report_options


def test_defaults_are_the_core_report_and_fields_are_validated_by_name():
    opts = ReportOptions()
    assert opts.sections == () and opts.scenarios is None and opts.controllers == ("M1", "M2", "M3", "M4")
    assert ReportOptions(tuned=True, deployment=True).sections == ("tuned design", "deployment")
    assert ReportOptions(scenarios=["circle"]).scenarios == ("circle",)  # any sequence, kept as a tuple
    with pytest.raises(MlrtInputError, match="`controllers` must be one of .*; got 'M5'"):
        ReportOptions(controllers=("M1", "M5"))
    with pytest.raises(MlrtInputError, match="`scenarios` must be one of .*; got 'track3'"):
        ReportOptions(scenarios=("track3",))
    with pytest.raises(MlrtInputError, match="`montecarlo` must be an integer"):
        ReportOptions(montecarlo=0)
    with pytest.raises(MlrtInputError, match="`calibrate` must be False unless a measured data set"):
        ReportOptions(calibrate=True)


def test_keywords_make_or_replace_the_options_and_an_unknown_one_is_named():
    base = ReportOptions(tuned=True)
    assert report_options(None, {}) == ReportOptions()
    assert report_options(base, {}) is base
    assert report_options(base, {"scenarios": ("circle",)}) == ReportOptions(
        tuned=True, scenarios=("circle",)
    )
    with pytest.raises(MlrtInputError, match="`tunde` must be a field of report.ReportOptions"):
        report_options(base, {"tunde": True})
    with pytest.raises(MlrtInputError, match="`options` must be a report.ReportOptions; got 'dict'"):
        report_options({"tuned": True}, {})
