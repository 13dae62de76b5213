"""Measured data: measured indices, trial logs, and their comparison with the simulated table.

>>> from mlrt_design.measured import publication_measurements, read_log, log_indices, compare
>>> measured = publication_measurements()          # the shipped data set (below)
>>> comparison = compare(measured, run_paper(config))   # ratio simulated / measured per cell
>>> log = read_log("trial.csv", scenario="track1-none")  # column scheme: `mlrt_design.measured.logs`
>>> log_indices(log).e_rms                          # same windows and functions as the simulation

Formats: the indices file in `mlrt_design.measured.indices`, the trial log in
`mlrt_design.measured.logs`. Bad files raise `MeasuredDataError` (an `MlrtInputError`) with one
line naming the file, the row and the column; files beyond `MAX_MEASURED_BYTES` are refused.

The shipped data set, ``mlrt_design/data/publication_measurements.csv`` (SI units), holds exactly
what the publication states for the table it built, F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270:

- Tables 1–4, controller M1 only, last trial: e_rms and e_max of track1-none, track2-none,
  track1-complex, track2-complex, track1-polyfoam and the circle (contour error). Given to
  0.001 µm / 0.001 mrad; the ``uncertainty`` column is half that rounding step.
- Sect. 4.3.1, the peak errors of the step experiments (index e_max_all), stated as "about":
  85 µm for M1 and M3 and 21 µm for M2 and M4 on track1-step; 22 mrad for M1 and M3 and 6 mrad for
  M2 and M4 on track2-step. Marked "approximate" in the ``note`` column, ``uncertainty`` ±1 in the
  last digit given (±1 µm, ±1 mrad).

The values were typed in from the publication; no other controller's table entries are included.
"""

from mlrt_design.measured._files import MAX_MEASURED_BYTES, MeasuredDataError
from mlrt_design.measured.compare import Comparison, Residual, compare
from mlrt_design.measured.indices import (
    INDEX_NAMES,
    PUBLICATION_MEASUREMENTS,
    MeasuredIndex,
    MeasuredIndices,
    indices_from_frame,
    publication_measurements,
    read_indices,
)
from mlrt_design.measured.logs import (
    LogIndices,
    TrialLog,
    log_from_frame,
    log_from_result,
    log_indices,
    read_log,
)

__all__ = [
    "MAX_MEASURED_BYTES",
    "MeasuredDataError",
    "INDEX_NAMES",
    "PUBLICATION_MEASUREMENTS",
    "MeasuredIndex",
    "MeasuredIndices",
    "read_indices",
    "indices_from_frame",
    "publication_measurements",
    "TrialLog",
    "LogIndices",
    "read_log",
    "log_from_frame",
    "log_from_result",
    "log_indices",
    "Residual",
    "Comparison",
    "compare",
]
