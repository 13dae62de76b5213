"""The committed report (reports/) is what the default configuration gives today.

Every number of the committed reports/results.json is recomputed, section by section, with the
functions `report.collect` runs for `mlrt-design report` (design checks, magnetic model,
coupling, the 32 runs and the ILC convergence, the tuned design beside it, the shipped measurements
against the default and the calibrated simulated table), and compared with it. The sections are
independent tests, so that the suite's workers share them; `results_dict` only gathers these
sections' `to_dict()`, and the report's assembly from them is `test_report_build`'s subject.

Runs are seeded from the configuration, so a fresh run repeats them; what may differ is rounding
from another BLAS or compiler, which stays near machine precision in these stable loops: rtol 1e-6
(the reported indices have 4 significant digits) and atol 1e-15 (SI numbers: the smallest
meaningful ones are tracking errors of ~1e-8 m). Timestamps, versions and wall times are not
compared. The calibration's results (`measurement.calibration`) are compared at rtol
CALIBRATION_RTOL: the optimiser stops when a step is below xtol = 3e-3 of the normalised bounds, so
a rounding difference that moves one iterate may stop it elsewhere within that tolerance (3e-3 of a
2.6-decade range is 1.8 % of a value); its path (`starts`) is not compared. The calibrated
predictions are recomputed from the committed calibrated parameters, so they are compared at RTOL.
When this fails after a deliberate change, regenerate: `mlrt-design report`.
"""

import json
import math
import re
from pathlib import Path

import pytest

from mlrt_design.config import Config
from mlrt_design.report.results import VOLATILE_KEYS

REPORT = Path(__file__).resolve().parents[1] / "reports"
COMMITTED = json.loads((REPORT / "results.json").read_text(encoding="utf-8"))
RTOL, ATOL = 1e-6, 1e-15
CALIBRATION_RTOL = 0.05

pytestmark = pytest.mark.slow


def _differences(a, b, path="", rtol=RTOL) -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        # a configuration's digest hashes its values bit for bit; those values are compared
        # below at RTOL (the tuned design's gains move in the last bits with the BLAS thread count)
        keys = (set(a) | set(b)) - VOLATILE_KEYS - {"config_digest"}
        if path.endswith(".calibration"):
            keys -= {"starts", "simulations"}
        return [
            d
            for k in sorted(keys)
            for d in _differences(
                a.get(k), b.get(k), f"{path}.{k}", CALIBRATION_RTOL if k == "calibration" else rtol
            )
        ]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} != {len(b)}"]
        return [
            d
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for d in _differences(x, y, f"{path}[{i}]", rtol)
        ]
    if (
        isinstance(a, bool)
        or isinstance(b, bool)
        or not isinstance(a, (int, float))
        or not isinstance(b, (int, float))
    ):
        return [] if a == b else [f"{path}: {a!r} != {b!r}"]
    if math.isclose(a, b, rel_tol=rtol, abs_tol=ATOL):
        return []
    return [f"{path}: {a!r} != {b!r}"]


def assert_committed(fresh: dict) -> None:
    """Every key of `fresh` (top-level results.json keys) equals the committed section."""
    from mlrt_design.design.checks import json_safe

    fresh = json.loads(json.dumps(json_safe(fresh)))
    diffs = [d for key in fresh for d in _differences(fresh[key], COMMITTED.get(key), key)]
    assert not diffs, f"{len(diffs)} numbers differ from reports/results.json, e.g. " + "; ".join(diffs[:5])


@pytest.fixture(scope="module")
def config() -> Config:
    return Config()


def test_committed_report_is_of_the_default_configuration_and_complete(config):
    from mlrt_design.report.provenance import provenance

    assert COMMITTED["provenance"]["config_sha256"] == provenance(config)["config_sha256"]
    # every listed file is there, every figure there is listed, and the Markdown links only those
    for rel in COMMITTED["files"]:
        assert (REPORT / rel).is_file(), rel
    figures = {f"figures/{p.name}" for p in (REPORT / "figures").glob("*.png")}
    assert figures == {f for f in COMMITTED["files"] if f.startswith("figures/")}
    linked = set(
        re.findall(r"\]\((figures/[^)]+\.png)\)", (REPORT / "stability_report.md").read_text("utf-8"))
    )
    assert linked and linked <= figures
    assert COMMITTED["robustness"] is None  # `mlrt-design report` runs no Monte-Carlo study


def test_design_checks(config):
    from mlrt_design.design import run_checks

    design = run_checks(config).to_dict()
    assert_committed({"ok": bool(design["ok"]), "checks": design["checks"], "design": design})


def test_magnetic_model(config):
    from mlrt_design.magnetics import force_constants
    from mlrt_design.report.accuracy import field_accuracy

    constants = force_constants(config)
    assert_committed(
        {
            "force_constants": constants.to_dict(),
            "field_accuracy": field_accuracy(config, constants.pose).to_dict(),
        }
    )


def test_coupling(config):
    from mlrt_design.dynamics import coupling_analysis

    assert_committed({"coupling": coupling_analysis(config).to_dict()})


@pytest.fixture(scope="module")
def paper(config):
    from mlrt_design.sim import run_paper

    return run_paper(config)


def test_experiments_and_ilc_convergence(config, paper):
    from mlrt_design.report.convergence import convergence_comparisons

    assert_committed(
        {
            "diverged_runs": [f"{r.controller} {r.scenario}" for r in paper.diverged],
            "experiments": paper.to_dict(),
            "ilc_convergence": [c.to_dict() for c in convergence_comparisons(config, paper)],
        }
    )


def test_tuned_design(config):
    from mlrt_design.report.tuned import collect_tuning

    assert_committed({"tuned_design": collect_tuning(config).to_dict()})


def test_measurement_against_the_default_table(config, paper):
    from mlrt_design.measured import publication_measurements
    from mlrt_design.report.measured import collect_measurement

    fresh = collect_measurement(config, paper, publication_measurements()).to_dict()
    committed = COMMITTED["measurement"]
    for key in ("source", "default", "default_sensor_indices"):
        diffs = _differences(fresh[key], committed[key], f"measurement.{key}")
        assert not diffs, diffs[:5]


def test_calibration(config):
    from mlrt_design.calibration import calibrate
    from mlrt_design.measured import publication_measurements

    # in this process: the screen and the starts are the same on any executor (seeded from the
    # configuration; only the count of simulations run elsewhere, not compared, differs), and
    # this worker's neighbour already fills the other core (`test_study_engine` and
    # `test_calibration` run them on local processes)
    result = calibrate(config, publication_measurements())
    diffs = _differences(
        result.to_dict(), COMMITTED["measurement"]["calibration"], "measurement.calibration", CALIBRATION_RTOL
    )
    assert not diffs, diffs[:5]


def test_calibrated_predictions(config):
    """The committed calibrated table (its parameters as committed) predicts the committed cells."""
    from mlrt_design.calibration.parameters import apply_parameters
    from mlrt_design.report.measured import indices_rows, sensor_indices
    from mlrt_design.sim import run_paper

    committed = COMMITTED["measurement"]
    values = {p["name"]: p["value"] for p in committed["calibration"]["parameters"]}
    calibrated = apply_parameters(config, values)
    predicted = sensor_indices(run_paper(calibrated, as_measured=True), config.dataset.index_signal)
    fresh = indices_rows(predicted)
    diffs = _differences(fresh, committed["calibrated_predictions"], "measurement.calibrated_predictions")
    assert not diffs, diffs[:5]
