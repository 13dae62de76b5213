"""The top-level namespace: the verbs a user starts with, resolved lazily to the subpackages."""

import subprocess
import sys

import pytest

import mlrt_design


@pytest.mark.parametrize(
    ("verb", "module", "name"),
    [
        ("check", "mlrt_design.design", "run_checks"),
        ("tune", "mlrt_design.design", "tune"),
        ("simulate", "mlrt_design.sim", "simulate"),
        ("run_paper", "mlrt_design.sim", "run_paper"),
        ("calibrate", "mlrt_design.calibration", "calibrate"),
        ("write_report", "mlrt_design.report", "write_report"),
        ("ReportOptions", "mlrt_design.report", "ReportOptions"),
    ],
)
def test_verb_is_the_subpackage_function(verb, module, name):
    """Each top-level verb is the very function its subpackage exports, not a wrapper."""
    import importlib

    assert getattr(mlrt_design, verb) is getattr(importlib.import_module(module), name)
    assert verb in mlrt_design.__all__
    assert verb in dir(mlrt_design)


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        mlrt_design.simulat  # noqa: B018


def test_import_loads_no_design_or_simulation():
    """`import mlrt_design` stays cheap: the verbs' subpackages load on first use only."""
    code = (
        "import sys, mlrt_design; "
        "print(sorted(m for m in sys.modules if m.split('.')[:2][-1] in "
        "('design', 'sim', 'report', 'calibration', 'magnetics')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
