"""Parameters of the lifted learning laws: norm-optimal ILC and its constrained (QP) form.

Both laws minimise, per trial, the cost of the next trial's ILC input u_{k+1} (added to the
reference of the PID(DC) loop, Eq. 17-18)

    J = w_e·‖e_{k+1}‖² + w_Δ·‖u_{k+1} − u_k‖² + w_u·‖u_{k+1}‖²,   e_{k+1} = e_k − N_r·(u_{k+1} − u_k)

with N_r the lifted sampled closed loop (`mlrt_design.design.lifted_laws`). e and u are both
positions (or angles) of the axis, so the weights are dimensionless and only their ratios matter.
"""

from __future__ import annotations

from dataclasses import dataclass

from mlrt_design import _validate as v

__all__ = [
    "NormOptimalSettings",
    "ConstrainedSettings",
    "law_names",
    "law_scales_gains",
    "register_law_name",
    "unregister_law_name",
]

#: the learning laws ``[ilc] law`` accepts, in registration order: the three built in (Eq. 18 and
#: the two lifted laws of this module), and every law a program adds with
#: `mlrt_design.design.laws.register_law` (which calls `register_law_name`)
_LAW_NAMES: list[str] = ["pd", "norm-optimal", "constrained"]
#: the laws whose learning gains are ilc.k_p and ilc.k_d (G_ILC of Eq. 18), which
#: dataset.learning_gain_scale scales (the design layer's `LearningLaw.scales_gains`)
_GAIN_SCALED: set[str] = {"pd"}


def law_names() -> tuple[str, ...]:
    """The registered learning-law names, the values ``ilc.law`` accepts."""
    return tuple(_LAW_NAMES)


def register_law_name(name: str, *, scales_gains: bool = False) -> None:
    """Accept `name` as ``ilc.law`` (idempotent); the design layer's registry calls this.

    scales_gains: the law learns with ilc.k_p and ilc.k_d (G_ILC of Eq. 18), so that
    dataset.learning_gain_scale applies to it (`law_scales_gains`)."""
    if not isinstance(name, str) or not name.strip():
        v.fail("law name", "a non-empty string", name)
    if name not in _LAW_NAMES:
        _LAW_NAMES.append(name)
    if name in _LAW_NAMES[3:]:
        (_GAIN_SCALED.add if scales_gains else _GAIN_SCALED.discard)(name)


def unregister_law_name(name: str) -> None:
    """Stop accepting `name` (a law a program registered; the built-in three stay)."""
    if name in _LAW_NAMES[3:]:
        _LAW_NAMES.remove(name)
        _GAIN_SCALED.discard(name)


def law_scales_gains(name: str) -> bool:
    """Whether the registered law `name` learns with ilc.k_p and ilc.k_d (G_ILC of Eq. 18), the
    gains dataset.learning_gain_scale scales."""
    v.one_of("ilc.law", name, law_names())
    return name in _GAIN_SCALED


@dataclass(frozen=True)
class NormOptimalSettings:
    """Norm-optimal ILC: weights of J = w_e·‖e_{k+1}‖² + w_Δ·‖Δu‖² + w_u·‖u_{k+1}‖² per trial.

    Per singular direction i of N_r (singular value σ_i) the trial-to-trial contraction is
    λ_i = w_Δ/(w_e·σ_i² + w_Δ + w_u) and the converged error e_∞/e_0 = w_u/(w_e·σ_i² + w_u).
    """

    weight_error: float = 1.0
    """w_e, weight on the next trial's error ‖e_{k+1}‖² [-]"""
    weight_change: float = 0.1
    """w_Δ, weight on the input change ‖u_{k+1} − u_k‖² [-]: larger learns slower and amplifies
    non-repetitive noise less (λ ≈ w_Δ/(w_e + w_Δ) where |N_r| ≈ 1: 0.091 per trial)"""
    weight_input: float = 1e-3
    """w_u, weight on the input itself ‖u_{k+1}‖² [-]: > 0 keeps the directions N_r cannot move
    (its zero singular values, the trial's last samples behind the delay) from drifting, so the
    trial-to-trial map is a strict contraction; it leaves w_u/(w_e·σ² + w_u) of the error there"""
    q_filter: bool = True
    """apply [ilc]'s Q (cut-off, damping, filtering) to the update, u_{k+1} = Q·(Q_u·u_k + L·e_k):
    keeps the law from inverting N_r above the cut-off, where the plant family's observer loops
    differ most from the nominal one (robust monotonic convergence over the family)"""

    def __post_init__(self):
        v.positive("ilc.norm_optimal.weight_error", self.weight_error)
        v.positive("ilc.norm_optimal.weight_change", self.weight_change)
        v.non_negative("ilc.norm_optimal.weight_input", self.weight_input)
        if not isinstance(self.q_filter, bool):
            v.fail("ilc.norm_optimal.q_filter", "true or false", self.q_filter)


@dataclass(frozen=True)
class ConstrainedSettings:
    """Constrained ILC: the norm-optimal cost minimised per trial by a QP within the amplifiers.

    The cost is ``[ilc.norm_optimal]``'s; the QP (cvxpy) keeps the axis's predicted command inside
    the share `command_fraction` of what the ±actuation.current_limit amplifiers give along it."""

    command_fraction: float = 0.9
    """share of the axis's command range at the nominal pose (every phase within
    ±actuation.current_limit, holding currents included) the predicted command may use [-]
    (< 1 leaves room for the allocation's change over the stroke and for the feedback's share)"""
    knot_spacing: int = 10
    """samples between the knots of the piecewise-linear correction the QP adds to the
    unconstrained step (1: every sample free; larger: a smaller QP) [samples]"""
    violation_weight: float = 1e6
    """weight of the ℓ1 penalty on command-bound violations that the QP cannot avoid, the
    violation in units of the command range and the correction's cost in units of the
    unconstrained step (the bound is soft so the QP always has a solution; with a large weight
    it is exact whenever the bound can be met) [-]"""
    solver: str = "CLARABEL"
    """cvxpy solver of the QP: CLARABEL (interior point, the default: a small dense convex QP),
    OSQP, SCS or HIGHS"""

    def __post_init__(self):
        v.positive("ilc.constrained.command_fraction", self.command_fraction)
        v.in_range("ilc.constrained.command_fraction", self.command_fraction, 0.0, 1.0)
        v.positive_int("ilc.constrained.knot_spacing", self.knot_spacing)
        v.positive("ilc.constrained.violation_weight", self.violation_weight)
        v.one_of("ilc.constrained.solver", self.solver, ("CLARABEL", "OSQP", "SCS", "HIGHS"))
