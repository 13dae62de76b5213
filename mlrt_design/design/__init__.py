"""Frequency-domain design: PID tuning and discretisation, margins, disturbance observer, ILC, checks."""

from mlrt_design.design.ilc import ilc_update, q_filter, q_filter_discrete, trial_samples
from mlrt_design.design.observer import continuous_observer, discrete_observer, velocity_estimator
from mlrt_design.design.pid import DISCRETIZATIONS, PidGains, axis_pid, discrete_pid, pid_statespace, tune_pid

__all__ = [
    "DISCRETIZATIONS",
    "PidGains",
    "axis_pid",
    "continuous_observer",
    "discrete_observer",
    "discrete_pid",
    "ilc_update",
    "pid_statespace",
    "q_filter",
    "q_filter_discrete",
    "trial_samples",
    "tune_pid",
    "velocity_estimator",
]
