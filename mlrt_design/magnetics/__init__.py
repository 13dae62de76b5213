"""Magnetics: the Halbach ring's field, the coils and their quadrature, the wrench map Γ(p)
(Eq. 1–4) and the current allocation (Eq. 6) of F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270.

Public API: `magnet_segments`, `coils`, `flux_density`; `wrench_matrix` (numpy Γ(pose), the
surrogate or the compiled quadrature: `gamma_form` says which), `wrench_matrix_function`
(casadi "pose" → "gamma"), `wrench_jacobian_function`; `allocate` and the allocation
Functions; the conditioning of Γ; the pose-space surrogate; `Imperfections`.

Modules, lowest first (no import cycles): geometry, imperfections, shipped (package data of
the default geometry) → field → wrench → compiled → surrogate, tables (Γ at fixed pose sets) →
gamma (the public Γ call) → allocation → conditioning; `python -m mlrt_design.magnetics
--write-package-data` regenerates the package data.
"""

from mlrt_design.magnetics.allocation import (
    AllocationResult,
    allocate,
    allocation_function,
    compiled_allocation_function,
    fast_allocation_function,
    pseudoinverse_allocation,
)
from mlrt_design.magnetics.conditioning import (
    ForceConstants,
    GammaConditioning,
    TurnSweep,
    force_constants,
    gamma_conditioning,
    pole_count_rank,
    turn_sweep,
)
from mlrt_design.magnetics.field import field_domain, field_function, field_model, flux_density
from mlrt_design.magnetics.gamma import SURROGATE_ACCURACY, gamma_form, wrench_matrix
from mlrt_design.magnetics.geometry import Coil, CoilNodes, MagnetSegment, coil_nodes, coils, magnet_segments
from mlrt_design.magnetics.imperfections import Imperfections, simulated_table_imperfections
from mlrt_design.magnetics.surrogate import (
    SurrogateSettings,
    WrenchSurrogate,
    surrogate_box,
    wrench_matrix_surrogate,
    wrench_surrogate,
    wrench_surrogate_function,
)
from mlrt_design.magnetics.wrench import wrench_jacobian_function, wrench_matrix_function

__all__ = [
    "AllocationResult",
    "Coil",
    "CoilNodes",
    "ForceConstants",
    "GammaConditioning",
    "Imperfections",
    "simulated_table_imperfections",
    "MagnetSegment",
    "SURROGATE_ACCURACY",
    "SurrogateSettings",
    "TurnSweep",
    "WrenchSurrogate",
    "allocate",
    "allocation_function",
    "coil_nodes",
    "coils",
    "compiled_allocation_function",
    "fast_allocation_function",
    "field_domain",
    "field_function",
    "field_model",
    "flux_density",
    "force_constants",
    "gamma_conditioning",
    "gamma_form",
    "magnet_segments",
    "pole_count_rank",
    "pseudoinverse_allocation",
    "surrogate_box",
    "turn_sweep",
    "wrench_jacobian_function",
    "wrench_matrix",
    "wrench_matrix_function",
    "wrench_matrix_surrogate",
    "wrench_surrogate",
    "wrench_surrogate_function",
]
