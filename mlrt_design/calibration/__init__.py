"""Calibration of the simulated table against measured indices (`calibrate`).

The simulated table's physical parameters — input-side forces the observer sees, measurement-side
errors it does not — and labelled assumptions about the data set's controller are fitted to the
measured cells with scipy's `least_squares` on log-residuals (`fit`); `CalibrationResult` reports
the estimates with their intervals, the identifiability, the residuals before and after, and
writes the calibrated configuration (`CalibrationResult.to_toml`).

>>> from mlrt_design.calibration import calibrate
>>> from mlrt_design.measured import publication_measurements
>>> result = calibrate(Config(), publication_measurements())   # doctest: +SKIP
"""

from mlrt_design.calibration.fit import DEFAULT_SCREEN, DEFAULT_STARTS, MAX_STARTS, calibrate
from mlrt_design.calibration.parameters import (
    DEFAULT_PARAMETERS,
    PARAMETER_NAMES,
    PARAMETERS,
    CalibrationParameter,
    apply_parameters,
    get_parameter,
)
from mlrt_design.calibration.problem import MODEL_SPREAD, CalibrationProblem, dataset_config
from mlrt_design.calibration.result import (
    RECONCILED_FACTOR,
    WEAK_DIRECTION,
    CalibrationResult,
    ParameterEstimate,
    StartRecord,
)

__all__ = [
    "calibrate",
    "CalibrationResult",
    "ParameterEstimate",
    "StartRecord",
    "CalibrationParameter",
    "CalibrationProblem",
    "PARAMETERS",
    "PARAMETER_NAMES",
    "DEFAULT_PARAMETERS",
    "DEFAULT_STARTS",
    "DEFAULT_SCREEN",
    "MAX_STARTS",
    "MODEL_SPREAD",
    "RECONCILED_FACTOR",
    "WEAK_DIRECTION",
    "apply_parameters",
    "get_parameter",
    "dataset_config",
]
