"""Frequency-domain design: PID tuning and discretisation, margins, disturbance observer, ILC, checks.

Kernels shared with the simulation (the analysed and the simulated controller are the same):
`axis_pid`/`tune_pid` → `PidGains`, `discrete_pid`, `discrete_observer`, `ilc_update`, and the
predictions `learning_factor`, `ilc_error_ratio`.

The results show themselves in a notebook: `CheckReport`, `AxisDesign`, `PidAnalysis`,
`DobAnalysis`, `IlcAnalysis` and `SigmaSweep` render a table of their key numbers with units
(``_repr_html_``), and the tabular ones have ``to_pandas()`` (pandas is optional)::

    from mlrt_design.config import Config
    from mlrt_design.design import run_checks

    report = run_checks(Config())
    report                          # one row per check: value, limit, passed
    report.to_pandas()              # the same as a DataFrame, indexed by check name
    report.axes["z"].dob.sweep.to_pandas()  # margins against σ, one row per σ
"""

from mlrt_design.design._freq import markov_parameters, ss_response
from mlrt_design.design.analysis import (
    AxisDesign,
    IlcAnalysis,
    IlcNorm,
    PidAnalysis,
    analyse_ilc,
    analyse_pid,
    design_axis,
    rescaled_design,
)
from mlrt_design.design.checks import Check, CheckReport, design_all_axes, run_checks
from mlrt_design.design.convergence import (
    ilc_error_ratio,
    learning_factor,
    learning_factor_parts,
    lifted_ilc_matrix,
    lifted_loop_matrix,
    lifted_norm,
    lifted_operator,
    reference_response,
)
from mlrt_design.design.dob import (
    DobAnalysis,
    DobVariant,
    SigmaSweep,
    analyse_dob,
    max_sigma,
    sigma_sweep,
)
from mlrt_design.design.estimate_bandwidth import effective_bandwidth_hz, estimate_bandwidth_hz
from mlrt_design.design.family import FamilyMember, plant_family
from mlrt_design.design.ilc import (
    g_ilc_response,
    ilc_update,
    ilc_update_adjoint,
    q_filter,
    q_filter_discrete,
    q_response,
    trial_samples,
)
from mlrt_design.design.ilc_synthesis import LearningSynthesis, synthesize_learning
from mlrt_design.design.loops import LoopParts, closed_loop, loop_gain, loop_parts
from mlrt_design.design.margins import LoopMargins, loop_margins, step_overshoot
from mlrt_design.design.observer import (
    continuous_observer,
    discrete_observer,
    observer_from_parameters,
    velocity_estimator,
)
from mlrt_design.design.observer_synthesis import ObserverSynthesis, ObserverTradeoff, synthesize_observer
from mlrt_design.design.pd_law import PdMetrics, learning_band_hz, pd_metrics
from mlrt_design.design.pid import (
    DISCRETIZATIONS,
    PidGains,
    axis_pid,
    discrete_pid,
    pid_statespace,
    tune_pid,
)
from mlrt_design.design.sampling import lagged_output, measurement_lag, sampled_plant
from mlrt_design.design.tuning import TuneResult, tune

__all__ = [
    "FamilyMember",
    "plant_family",
    "LearningSynthesis",
    "PdMetrics",
    "learning_band_hz",
    "pd_metrics",
    "synthesize_learning",
    "AxisDesign",
    "Check",
    "CheckReport",
    "DobAnalysis",
    "DobVariant",
    "IlcAnalysis",
    "IlcNorm",
    "LoopMargins",
    "PidAnalysis",
    "analyse_dob",
    "analyse_ilc",
    "analyse_pid",
    "design_all_axes",
    "design_axis",
    "effective_bandwidth_hz",
    "estimate_bandwidth_hz",
    "ObserverSynthesis",
    "ObserverTradeoff",
    "synthesize_observer",
    "TuneResult",
    "tune",
    "loop_margins",
    "max_sigma",
    "sigma_sweep",
    "SigmaSweep",
    "observer_from_parameters",
    "rescaled_design",
    "run_checks",
    "step_overshoot",
    "DISCRETIZATIONS",
    "LoopParts",
    "PidGains",
    "axis_pid",
    "closed_loop",
    "continuous_observer",
    "discrete_observer",
    "discrete_pid",
    "g_ilc_response",
    "ilc_error_ratio",
    "ilc_update",
    "ilc_update_adjoint",
    "learning_factor",
    "learning_factor_parts",
    "lifted_ilc_matrix",
    "lifted_loop_matrix",
    "lifted_norm",
    "lifted_operator",
    "loop_gain",
    "loop_parts",
    "markov_parameters",
    "pid_statespace",
    "q_filter",
    "q_filter_discrete",
    "q_response",
    "reference_response",
    "sampled_plant",
    "ss_response",
    "lagged_output",
    "measurement_lag",
    "trial_samples",
    "tune_pid",
    "velocity_estimator",
]
