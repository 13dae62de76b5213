"""Robustness of a design: parameter sweeps over configuration keys (and Monte-Carlo tolerance studies).

>>> from mlrt_design.robustness import parse_set, run_sweep
>>> key, values = parse_set("observer.sigma=200:2000:10")
>>> result = run_sweep(config, {key: values, "ilc.k_p": [0.05, 0.2, 0.5]}, out="sweep-out")
>>> result.summary["yield"], result.to_pandas(), result.plot_contour()

Both run on the study engine (`mlrt_design.study`): locally or on a Dask cluster, in chunks
written as they finish, resumable, with the same rows whatever the workers.
"""

from mlrt_design.robustness.axes import load_axes, parse_set, validate_grid
from mlrt_design.robustness.sweep import SweepResult, check_row, relative_margin, resume_sweep, run_sweep

__all__ = [
    "SweepResult",
    "check_row",
    "load_axes",
    "parse_set",
    "relative_margin",
    "resume_sweep",
    "run_sweep",
    "validate_grid",
]
