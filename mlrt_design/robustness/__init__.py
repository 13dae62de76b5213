"""Robustness of a design: Monte-Carlo tolerance analysis of built tables (`montecarlo`) and
parameter sweeps over configuration keys (`sweep`).

The controller is designed once on the nominal configuration; each Monte-Carlo sample is one
built table drawn from ``config.tolerances`` (`table`), and evaluates the design conditions on
it (`conditions`) and, optionally, simulated experiments. A sweep sets configuration keys over
a grid (`axes`) and evaluates the design gate of `design.run_checks` at every point.

>>> from mlrt_design.robustness import parse_set, run_montecarlo, run_sweep
>>> mc = run_montecarlo(config, 500, out="mc-out")          # yield of built tables
>>> key, values = parse_set("observer.sigma=200:2000:10")
>>> sw = run_sweep(config, {key: values, "ilc.k_p": [0.05, 0.2, 0.5]}, out="sweep-out")
>>> sw.summary["yield"], sw.to_pandas(), sw.plot_contour()

Both run on the study engine (`mlrt_design.study`): locally or on a Dask cluster, in chunks
written as they finish, resumable, with the same rows whatever the workers.
"""

from mlrt_design.robustness.axes import load_axes, parse_set, validate_grid
from mlrt_design.robustness.montecarlo import (
    MonteCarloResult,
    montecarlo_study,
    resume_montecarlo,
    run_montecarlo,
    summarize_montecarlo,
)
from mlrt_design.robustness.sweep import SweepResult, check_row, relative_margin, resume_sweep, run_sweep

__all__ = [
    "MonteCarloResult",
    "SweepResult",
    "check_row",
    "load_axes",
    "montecarlo_study",
    "parse_set",
    "relative_margin",
    "resume_montecarlo",
    "resume_sweep",
    "run_montecarlo",
    "run_sweep",
    "summarize_montecarlo",
    "validate_grid",
]
