"""Magnetics: the Halbach ring's field, the coils and their quadrature, the wrench map Γ(p).

Public API (BRIEF §2, issue 2): `magnet_segments`, `coils`, `flux_density`, `wrench_matrix`,
`wrench_matrix_function` (casadi "pose" → "gamma"), `wrench_jacobian_function`, `Imperfections`.
"""

from mlrt_design.magnetics.field import field_domain, field_function, field_model, flux_density
from mlrt_design.magnetics.geometry import Coil, CoilNodes, MagnetSegment, coil_nodes, coils, magnet_segments
from mlrt_design.magnetics.imperfections import Imperfections
from mlrt_design.magnetics.wrench import wrench_jacobian_function, wrench_matrix, wrench_matrix_function

__all__ = [
    "Coil",
    "CoilNodes",
    "Imperfections",
    "MagnetSegment",
    "coil_nodes",
    "coils",
    "field_domain",
    "field_function",
    "field_model",
    "flux_density",
    "magnet_segments",
    "wrench_jacobian_function",
    "wrench_matrix",
    "wrench_matrix_function",
]

# allocation (Eq. 6), conditioning of Γ and its C code (magnetics-allocation)
from mlrt_design.magnetics.allocation import (  # noqa: E402
    AllocationResult,
    allocate,
    allocation_function,
    pseudoinverse_allocation,
)
from mlrt_design.magnetics.compiled import compiled_allocation_function  # noqa: E402
from mlrt_design.magnetics.conditioning import (  # noqa: E402
    ForceConstants,
    GammaConditioning,
    TurnSweep,
    force_constants,
    gamma_conditioning,
    pole_count_rank,
    turn_sweep,
)

__all__ += [
    "AllocationResult",
    "allocate",
    "allocation_function",
    "pseudoinverse_allocation",
    "compiled_allocation_function",
    "ForceConstants",
    "GammaConditioning",
    "force_constants",
    "gamma_conditioning",
    "pole_count_rank",
    "TurnSweep",
    "turn_sweep",
]

# pose-space surrogate of Γ: the real-time form of the wrench map (magnetics-surrogate)
from mlrt_design.magnetics.surrogate import (  # noqa: E402
    SurrogateSettings,
    WrenchSurrogate,
    fast_allocation_function,
    surrogate_box,
    wrench_matrix_surrogate,
    wrench_surrogate,
    wrench_surrogate_function,
)

__all__ += [
    "SurrogateSettings",
    "WrenchSurrogate",
    "fast_allocation_function",
    "surrogate_box",
    "wrench_matrix_surrogate",
    "wrench_surrogate",
    "wrench_surrogate_function",
]
