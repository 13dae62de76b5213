"""The tuned design beside the publication's: everything the report's comparison section shows.

`collect_tuning` runs `design.tuning.tune` on the report's configuration, the experiment suite
on the tuned configuration, the per-trial prediction against simulation for it, and the
learning factor of both designs against frequency (nominal loop and worst family member).
Cost on 2 cores (measured, `mlrt-design report`, load ≈ 5): the syntheses 12–24 s, the
32-run suite on the tuned design 10 s with compiled C (about 40 s in the VM), the comparisons 2 s,
three more figures; 77.5 s for the whole report against about 30–40 s without. `mlrt-design
report` includes it (the design a tuning would give is what its reader wants to see beside the
configured one; the rest of the report stays about the configured design); `--no-tuned` and the
library's `collect(..., tuned=False)` default leave it out.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mlrt_design.config import Config

__all__ = ["TuningData", "collect_tuning", "learning_curves", "FREQUENCIES_HZ"]

#: frequencies [Hz] of the learning-factor comparison: 0.1 Hz to just below Nyquist at 1 kHz
FREQUENCIES_HZ = np.geomspace(0.1, 499.0, 300)


@dataclass
class TuningData:
    """The comparison's results: the `TuneResult`, the tuned design's experiment suite
    (`PaperResult`) and convergence comparisons, and learning-factor curves
    {label: (nominal, worst over the family)} on `frequencies_hz` [Hz]."""

    result: Any
    paper: Any
    comparisons: list
    frequencies_hz: np.ndarray
    curves: dict[str, tuple[np.ndarray, np.ndarray]]
    band_hz: float
    timing: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        from mlrt_design._json import json_safe

        return json_safe(
            {
                "tune": self.result.to_dict(),
                "experiments": self.paper.to_dict(),
                "ilc_convergence": [c.to_dict() for c in self.comparisons],
                "learning_factor": {
                    "frequencies_hz": self.frequencies_hz,
                    **{k: {"nominal": a, "family_worst": b} for k, (a, b) in self.curves.items()},
                },
                "band_hz": self.band_hz,
            }
        )


def learning_curves(config: Config, frequencies_hz=FREQUENCIES_HZ, axis: str = "z"):
    """(nominal, worst over the plant family) |Q(1 − L·N_r)| of `config`'s PD law at `frequencies_hz`."""
    from mlrt_design.design import learning_factor
    from mlrt_design.design.family import plant_family

    f = np.asarray(frequencies_hz, dtype=float)
    nominal = learning_factor(config, axis, f)
    worst = np.max(
        [
            learning_factor(m.config, axis, f, observer=m.observer, theta_scale=m.theta_scale)
            for m in plant_family(config, axis)
        ],
        axis=0,
    )
    return nominal, worst


def collect_tuning(
    config: Config,
    *,
    progress: Callable[[int, int, str], None] | None = None,
    controllers=None,
    scenarios=None,
) -> TuningData:
    """Tune `config`, run the suite on the tuned design and compare it with `config`'s (module docstring)."""
    from mlrt_design._resultcache import cached
    from mlrt_design.design.pd_law import learning_band_hz
    from mlrt_design.design.tuning import tune
    from mlrt_design.report.convergence import convergence_comparisons
    from mlrt_design.sim import CONTROLLER_NAMES, SCENARIO_NAMES, run_paper

    timing = {}
    t = time.perf_counter()
    result = cached("tune", lambda: tune(config), config)
    timing["tune"] = time.perf_counter() - t
    t = time.perf_counter()
    paper = run_paper(
        result.config,
        progress=progress,
        controllers=controllers or CONTROLLER_NAMES,
        scenarios=scenarios or SCENARIO_NAMES,
    )
    timing["tuned_experiments"] = time.perf_counter() - t
    t = time.perf_counter()
    comparisons = convergence_comparisons(result.config, paper)
    curves = {"configured": learning_curves(config), "tuned": learning_curves(result.config)}
    timing["tuned_convergence"] = time.perf_counter() - t
    return TuningData(
        result, paper, comparisons, FREQUENCIES_HZ, curves, learning_band_hz(result.config), timing
    )
