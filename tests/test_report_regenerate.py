"""The committed report (reports/) is what the default configuration gives today.

Regenerates the whole report (design, checks, the 32 runs, the tuned design beside it, the shipped
measurements against the default and the calibrated simulated table) into a temporary folder and
compares every number of its results.json with the committed reports/results.json. Runs are
seeded from the configuration, so a fresh run repeats them; what may differ is rounding from
another BLAS or compiler, which stays near machine precision in these stable loops: rtol 1e-6
(the reported indices have 4 significant digits) and atol 1e-15 (SI numbers: the smallest
meaningful ones are tracking errors of ~1e-8 m). Timestamps, versions and wall times are not
compared. The calibration's results (`measurement.calibration` and the calibrated predictions) are
compared at rtol CALIBRATION_RTOL: the optimiser stops when a step is below xtol = 3e-3 of the
normalised bounds, so a rounding difference that moves one iterate may stop it elsewhere within that
tolerance (3e-3 of a 2.6-decade range is 1.8 % of a value); its path (`starts`) is not compared.
When this fails after a deliberate change, regenerate: `mlrt-design report`.
"""

import json
import math
from pathlib import Path

import pytest

from mlrt_design.config import Config
from mlrt_design.measured import publication_measurements
from mlrt_design.report import write_report
from mlrt_design.report.results import VOLATILE_KEYS
from mlrt_design.study import make_executor

COMMITTED = Path(__file__).resolve().parents[1] / "reports" / "results.json"
RTOL, ATOL = 1e-6, 1e-15
CALIBRATION_RTOL = 0.05


def _differences(a, b, path="", rtol=RTOL) -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        keys = (set(a) | set(b)) - VOLATILE_KEYS
        if path.endswith(".calibration"):
            keys -= {"starts", "simulations"}
        return [
            d
            for k in sorted(keys)
            for d in _differences(
                a.get(k),
                b.get(k),
                f"{path}.{k}",
                CALIBRATION_RTOL if k in ("calibration", "calibrated_predictions") else rtol,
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


@pytest.mark.slow
def test_regenerating_the_committed_report_gives_the_same_numbers(tmp_path):
    committed = json.loads(COMMITTED.read_text(encoding="utf-8"))
    # as `mlrt-design report` writes it (its calibration's starts on two local processes)
    outcome = write_report(
        Config(),
        tmp_path,
        tuned=True,
        measured=publication_measurements(),
        calibrate=True,
        executor=make_executor(workers=2),
    )
    fresh = json.loads((tmp_path / "results.json").read_text(encoding="utf-8"))
    assert outcome.passed == committed["ok"]
    assert fresh["provenance"]["config_sha256"] == committed["provenance"]["config_sha256"]
    diffs = _differences(fresh, committed)
    assert not diffs, f"{len(diffs)} numbers differ from reports/results.json, e.g. " + "; ".join(diffs[:5])
    # and the committed Markdown links only figures that are there
    assert sorted(fresh["files"]) == sorted(committed["files"])
    for rel in committed["files"]:
        assert (COMMITTED.parent / rel).is_file(), rel
