"""Rigid-body dynamics of the mover (Eq. 5), equilibrium, linearisation, the per-axis plants
(Eq. 7–8) and the coupling left after allocation (Eq. 6).

Kernels are `casadi.Function`s (`rigid_body_function`, `rigid_body_step`); every function
that needs the current–wrench map takes it as `wrench_matrix` (a `casadi.Function`
pose → Γ, a constant (6, 8) array, or None for `magnetics.wrench_matrix_function(config)`).
"""

from mlrt_design.dynamics.axes import AXES, AXIS_UNITS, axis_inertia, axis_plant
from mlrt_design.dynamics.coupling import (
    CouplingResult,
    SchemeCoupling,
    axis_interaction,
    command_scale,
    coupling_analysis,
    default_pose_error,
    perron_interaction,
    working_range_grid,
)
from mlrt_design.dynamics.decoupling import COMMAND_NAMES, AllocationScheme, TorqueFrame, decoupled_plant
from mlrt_design.dynamics.equilibrium import (
    Equilibrium,
    equilibrium,
    inertia_matrix,
    linearize,
    magnetic_stiffness,
    nominal_pose,
    weight_wrench,
)
from mlrt_design.dynamics.rigid_body import (
    CURRENT_NAMES,
    EXTERNAL_WRENCH_NAMES,
    STATE_NAMES,
    WRENCH_NAMES,
    RotationModel,
    euler_rate_matrix,
    resolve_wrench_matrix,
    rigid_body_function,
    rigid_body_step,
    rotation_matrix,
)

__all__ = [
    "AXES",
    "AXIS_UNITS",
    "axis_inertia",
    "axis_plant",
    "STATE_NAMES",
    "CURRENT_NAMES",
    "WRENCH_NAMES",
    "EXTERNAL_WRENCH_NAMES",
    "COMMAND_NAMES",
    "RotationModel",
    "AllocationScheme",
    "TorqueFrame",
    "rotation_matrix",
    "euler_rate_matrix",
    "resolve_wrench_matrix",
    "rigid_body_function",
    "rigid_body_step",
    "Equilibrium",
    "equilibrium",
    "nominal_pose",
    "weight_wrench",
    "inertia_matrix",
    "magnetic_stiffness",
    "linearize",
    "decoupled_plant",
    "CouplingResult",
    "SchemeCoupling",
    "coupling_analysis",
    "axis_interaction",
    "command_scale",
    "perron_interaction",
    "working_range_grid",
    "default_pose_error",
]
