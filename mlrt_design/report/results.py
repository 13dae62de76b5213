"""`results.json`: every number of the report, JSON-safe, SI units.

Top-level keys: `ok` (every design check passed), `checks` (name, passed, value, limit,
description), `design` (the `mlrt-design check --json` document: per-axis PID, DOB, ILC and the
wrench map), `force_constants`, `coupling`, `ilc_convergence` (predicted and simulated per-trial
e_RMS), `experiments` (the 32 runs as `mlrt-design paper --json` gives them), `provenance`
(config SHA-256, versions), `generated` (UTC time), `timing` (stage wall times [s]) and `files`
(the report's own files, so a later report replaces exactly these).
"""

from __future__ import annotations

from mlrt_design.design.checks import json_safe

__all__ = ["results_dict", "VOLATILE_KEYS"]

#: keys whose values change from run to run without the numbers changing
VOLATILE_KEYS = frozenset({"generated", "timing", "versions", "wall_time", "backend", "files"})


def results_dict(data, comparisons, prov: dict, *, generated: str, files: list[str]) -> dict:
    """The JSON document of a report (see the module docstring)."""
    design = data.checks.to_dict()
    experiments = data.paper.to_dict()
    constants = data.force_constants
    return json_safe(
        {
            "ok": bool(data.checks.ok),
            "diverged_runs": [f"{r.controller} {r.scenario}" for r in data.paper.diverged],
            "checks": design["checks"],
            "design": design,
            "force_constants": constants.to_dict() if hasattr(constants, "to_dict") else constants,
            "coupling": data.coupling.to_dict(),
            "ilc_convergence": [c.to_dict() for c in comparisons],
            "experiments": experiments,
            "provenance": prov,
            "generated": generated,
            "timing": dict(data.timing),
            "files": files,
        }
    )
