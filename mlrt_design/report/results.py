"""`results.json`: every number of the report, JSON-safe, SI units.

Top-level keys: `ok` (every design check passed), `checks` (name, passed, value, limit,
description), `design` (the `mlrt-design check --json` document: per-axis PID, DOB, ILC and the
wrench map), `force_constants`, `field_accuracy` (the field model against the exact field at the
quadrature nodes), `coupling`, `ilc_convergence` (predicted and simulated per-trial
e_RMS), `experiments` (the 32 runs as `mlrt-design paper --json` gives them), `tuned_design` (with
the comparison section: the `tune` result, the tuned design's experiments, convergence comparisons
and learning factors), `robustness` (the Monte-Carlo study's summary.json, or None), `measurement`
(the measured data set against the default and the calibrated model, or None), `frf` (with a
measured FRF: the `check --frf` rows, figures and notes, the points outside the envelope), `provenance`
(the measured data set against the default and the calibrated model, or None), `deployment` (the
exported C controller: its export.json, equivalence in the loop, timing summary, library size; only
with ``deployment=True``, so a report without it has the keys it had before), `provenance`
(config SHA-256, versions), `generated` (UTC time), `timing` (stage wall times [s]) and `files`
(the report's own files, so a later report replaces exactly these).
"""

from __future__ import annotations

from mlrt_design.design.checks import json_safe

__all__ = ["results_dict", "VOLATILE_KEYS"]

#: keys whose values change from run to run without the numbers changing
VOLATILE_KEYS = frozenset({"generated", "timing", "versions", "wall_time", "backend", "files"})


def results_dict(data, *, generated: str, files: list[str]) -> dict:
    """The JSON document of a report (see the module docstring) from the collected `data`."""
    design = data.checks.to_dict()
    experiments = data.paper.to_dict()
    constants = data.force_constants
    return json_safe(
        {
            "ok": bool(data.passed),
            "diverged_runs": [f"{r.controller} {r.scenario}" for r in data.paper.diverged],
            "checks": design["checks"],
            "design": design,
            "force_constants": constants.to_dict() if hasattr(constants, "to_dict") else constants,
            "field_accuracy": None if data.field_accuracy is None else data.field_accuracy.to_dict(),
            "coupling": data.coupling.to_dict(),
            "ilc_convergence": [c.to_dict() for c in data.comparisons],
            "experiments": experiments,
            **({"tuned_design": data.tuning.to_dict()} if getattr(data, "tuning", None) is not None else {}),
            "robustness": None if data.robustness is None else data.robustness.summary,
            "measurement": None if getattr(data, "measurement", None) is None else data.measurement.to_dict(),
            **({"frf": data.frf.to_dict()} if getattr(data, "frf", None) is not None else {}),
            **(
                {"deployment": data.deployment.to_dict()}
                if getattr(data, "deployment", None) is not None
                else {}
            ),
            "provenance": data.provenance,
            "generated": generated,
            "timing": dict(data.timing),
            "files": files,
        }
    )
